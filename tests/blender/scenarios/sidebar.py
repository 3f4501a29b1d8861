"""Scenario: the sidebar as an animator meets it, in one Blender launch.

- follow: the panel follows the active armature (and a character mesh's armature), a pin
  keeps one, picking one in the field pins it;
- body parts: groups of the model's joints under the rig's own bone names (a Mixamo rig),
  the SMPL name in each tooltip, a group toggle sets its joints, "Keyed bones" picks the
  joints keyed after the prompt;
- words: the conditioning lists show the model file's display names, `none` as "Any";
  a model file without them shows the raw names;
- widths: every text the main panel and its sub-panels draw, in many states, with the
  width it needs and gets at the sidebar's default width (common.Recorder);
- click: the panel's button as a click runs it (INVOKE_DEFAULT; synchronous in background
  mode): the scene's end frame (or the preview range) reaches the continuation's end, the
  current frame jumps to its first frame, one undo puts all of it back; a script's call
  (EXEC) leaves the range alone;
- variations: the last run's list, switching, keep, delete the others;
- progress: a run held at its third frame: the panel's and the status bar's bar, frames
  and time left; the Cancel button cancels it;
- clamp: controlled keys that leave the model's range for a known share of the frames are
  named with that share, and come back exactly as keyed;
- confidence: the Rig mapping sub-panel's joint map on a rig the engine maps by its
  hierarchy: each row's bone with the engine's confidence (a percentage below certainty, the
  ERROR icon below 75%) and why, the same once kept on the armature; a bone the animator
  picks is certain, and stays so through saving and reopening the .blend file (last: it
  reopens the file).
"""

import math
import os
import random
import threading

import bpy
import common
import retarget_rigs as rigs

args = common.arguments()
addon, dn, prefs = common.install_with_model(args)
result = {"blender": bpy.app.version_string}
texts = []  # every text drawn, with the state it was drawn in


def draw_all(state: str) -> dict:
    """Draws the main panel and every sub-panel that polls; returns the main panel's log."""
    logs = {}
    for cls in (
        addon.panel.DANCELM_PT_panel,
        addon.panel.DANCELM_PT_variations,
        addon.mapping_panel.DANCELM_PT_rig_mapping,
        addon.panel.DANCELM_PT_sampling,
        addon.panel.DANCELM_PT_model,
    ):
        if hasattr(cls, "poll") and not cls.poll(bpy.context):
            continue
        log = common.draw_panel(cls)
        logs[cls.__name__] = log
        texts.extend(dict(t, state=state, panel=cls.bl_label) for t in log["texts"])
    return logs


SHORT_JOINTS = {addon.mapping_panel.short_joint(j): j for j in addon.mapping.SMPL_JOINTS}


def joint_rows(log: dict) -> dict:
    """The joint map of a drawn Rig mapping sub-panel, per SMPL joint: its row's text (the
    wrapped lines joined by spaces), the icon of the row's first line, and its "why:" text."""
    rows, joint, part = {}, None, None
    for text, icon in log["label_icons"]:
        head = text.split(":", 1)[0]  # a row may wrap right after "L elbow:"
        if head in SHORT_JOINTS and text.startswith(head + ":"):
            joint, part = SHORT_JOINTS[head], "text"
            rows[joint] = {"text": text, "icon": icon, "why": ""}
        elif joint is not None and text.startswith("why: "):
            part = "why"
            rows[joint]["why"] = text
        elif joint is not None and text.startswith("place: "):
            part = None
        elif joint is not None and part is not None:
            rows[joint][part] += " " + text
    return rows


def set_active(obj):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)


scene, smpl = common.build_scene(addon, fps=30, prompt_end=24, control_end=72, name="Armature")
s = scene.dancelm
mix = rigs.mixamo(addon, "Mixamo", random.Random(3))
body = bpy.data.objects.new("Body", bpy.data.meshes.new("Body"))
scene.collection.objects.link(body)
body.parent = mix

# --- follow the active armature, pin --------------------------------------------------------
follow = {}
panel_name = lambda: getattr(addon.armature_target.panel_armature(bpy.context), "name", None)  # noqa: E731
set_active(smpl)
follow["active_smpl"] = panel_name()
follow["label_active_smpl"] = draw_all("following Armature")["DANCELM_PT_panel"]["labels"][0]
set_active(mix)
follow["active_mixamo"] = panel_name()
set_active(body)
follow["active_mesh"] = panel_name()
s.pin_armature = True
follow["pinned_armature"] = s.armature.name if s.armature else None
set_active(smpl)
follow["pinned_then_active_smpl"] = panel_name()
follow["pinned_shows_field"] = "armature" in draw_all("pinned Mixamo")["DANCELM_PT_panel"]["props"]
s.pin_armature = False
follow["unpinned"] = panel_name()
s.armature = mix  # picked in the field (or by a script): pins it
follow["picked_pins"] = s.pin_armature
follow["picked"] = panel_name()
s.pin_armature = False
result["follow"] = follow

# --- body parts, on the Mixamo rig ----------------------------------------------------------
set_active(mix)
model = addon.models.load(args["model"])
controllable = ["root"] + list(model.tokenizer.joints)
for g in addon.body_parts.GROUPS:
    setattr(s, f"show_{g.id}", True)
log = draw_all("Mixamo, groups open")["DANCELM_PT_panel"]
rna = s.controlled.bl_rna.properties
parts = {"groups": {}, "tooltips": {}}
for g in addon.body_parts.GROUPS:
    parts["groups"][g.label] = addon.body_parts.members(g, controllable)
for j in controllable:
    parts["tooltips"][j] = rna[j].description
parts["group_labels"] = [g.label for g in addon.body_parts.GROUPS]
parts["checkbox_texts"] = [
    t["text"]
    for t in log["texts"]
    if t["where"].startswith("prop ") and t["where"].split()[1] in controllable
]
s.controlled.group_left_arm = True
parts["after_left_arm"] = sorted(j for j in controllable if getattr(s.controlled, j))
parts["group_left_arm_on"] = s.controlled.group_left_arm
s.controlled.left_elbow = False
parts["partial_group_on"] = s.controlled.group_left_arm
parts["partial_texts"] = [
    t["text"]
    for t in draw_all("Mixamo, left arm half on")["DANCELM_PT_panel"]["texts"]
    if t["where"].startswith("prop group_") and "/" in t["text"]
]
bpy.ops.dancelm.control_none()
parts["after_none"] = sorted(j for j in controllable if getattr(s.controlled, j))
# "Keyed bones" on the SMPL rig: its arms are keyed up to frame 72, the rest in the prompt.
set_active(smpl)
parts["keyed_ret"] = sorted(bpy.ops.dancelm.control_keyed_bones())
parts["keyed"] = sorted(j for j in controllable if getattr(s.controlled, j))
result["parts"] = parts

# --- conditioning values in words -----------------------------------------------------------
words = {}


def enum_items(group):
    """(identifier, name shown, tooltip) of a conditioning list, as Blender resolves them."""
    ids = [i[0] for i in addon.panel._condition_items(group)(s, bpy.context)]
    return [
        (
            v,
            bpy.types.UILayout.enum_item_name(s, group, v),
            bpy.types.UILayout.enum_item_description(s, group, v),
        )
        for v in ids
    ]


for group in ("dancer", "genre", "music"):
    words[group] = enum_items(group)
s.genre = "salsa"
s.dancer = "cmu60"
log = draw_all("labelled model, salsa")["DANCELM_PT_panel"]
words["shown"] = [
    t["text"] for t in log["texts"] if t["where"].startswith(("prop genre", "prop dancer"))
]
words["salsa_labels"] = log["labels"]
s.genre = "walk"  # the salsa lead never walks in the training data: said, not refused
words["walk_labels"] = draw_all("labelled model, salsa dancer walking")["DANCELM_PT_panel"][
    "labels"
]
s.genre = "salsa"
prefs.model_path = args["old_model"]
bpy.context.view_layer.update()
words["old"] = {g: [item[:2] for item in enum_items(g)] for g in ("dancer", "genre")}
draw_all("old model")
prefs.model_path = os.path.join(
    os.path.dirname(args["result"]), "no such folder", "missing-model.safetensors"
)
words["missing_model_labels"] = draw_all("model missing")["DANCELM_PT_panel"]["labels"]
prefs.model_path = args["model"]
s.genre, s.dancer = "salsa", "cmu60"
result["words"] = words

# --- the joint map and notes in the sub-panel, on the Mixamo rig with a kept mapping ---------
set_active(mix)
s.show_mapping = True
confidence = {
    "preset_rows": joint_rows(
        draw_all("Mixamo, joint map (auto-detected)")["DANCELM_PT_rig_mapping"]
    )
}
assert bpy.ops.dancelm.rig_map_keep(armature="Mixamo", preset="Mixamo") == {"FINISHED"}
mix.dancelm_rig_map.show_all = True
draw_all("Mixamo, joint map (kept, all fields)")
s.show_mapping = False
set_active(smpl)

# --- a click: timeline, undo, variations ----------------------------------------------------
s.controlled.left_shoulder = s.controlled.left_elbow = True
s.frames = 36
s.variations = 3
s.seed = 7
button = common.button(
    common.draw_panel(addon.panel.DANCELM_PT_panel), "dancelm.generate_from_panel"
)
result["button"] = button
click = {"before": [scene.frame_start, scene.frame_end, scene.frame_current]}
bpy.ops.ed.undo_push(message="before DanceLM")
click["ret"] = sorted(bpy.ops.dancelm.generate_from_panel("INVOKE_DEFAULT", True, **button))
click["after"] = [scene.frame_start, scene.frame_end, scene.frame_current]
click["preview"] = bpy.context.scene.use_preview_range
click["listed"] = [item.action.name for item in bpy.context.scene.dancelm.results]
click["assigned"] = bpy.data.objects["Armature"].animation_data.action.name
bpy.ops.ed.undo()
scene = bpy.context.scene
click["after_undo"] = [scene.frame_start, scene.frame_end, scene.frame_current]
click["after_undo_actions"] = sorted(
    a.name for a in bpy.data.actions if a.name.startswith("ArmatureAction")
)
click["after_undo_listed"] = len(scene.dancelm.results)
# A script's call of dancelm.generate_continuation (the same properties) leaves the range alone.
exec_ret = bpy.ops.dancelm.generate_continuation(
    "EXEC_DEFAULT", True, **dict(button, variations=1, frames=12)
)
click["exec"] = {
    "ret": sorted(exec_ret),
    "range": [scene.frame_start, scene.frame_end, scene.frame_current],
}
bpy.ops.ed.undo()
scene = bpy.context.scene
result["click"] = click

variations = {}
ret = bpy.ops.dancelm.generate_from_panel("INVOKE_DEFAULT", True, **button)
s = bpy.context.scene.dancelm
variations["ret"] = sorted(ret)
variations["listed"] = [(item.label, item.action.name) for item in s.results]
draw_all("three variations")
arm = bpy.data.objects["Armature"]
variations["use_ret"] = sorted(bpy.ops.dancelm.use_variation(index=1))
variations["assigned_after_use"] = arm.animation_data.action.name
varlog = common.draw_panel(addon.panel.DANCELM_PT_variations)
variations["rows"] = [[op.idname, op.values.get("index")] for op in varlog["operators"]]
variations["panel_texts"] = [t["text"] for t in varlog["texts"]]
s.results[2].keep = True
variations["delete_ret"] = sorted(bpy.ops.dancelm.delete_other_variations())
variations["left"] = sorted(a.name for a in bpy.data.actions if a.name.startswith("ArmatureAction"))
variations["listed_after_delete"] = [item.action.name for item in s.results]
variations["assigned_after_delete"] = arm.animation_data.action.name
result["variations"] = variations

# The preview range, as the preference asks.
prefs.extend_range = "PREVIEW"
end_before = bpy.context.scene.frame_end
preview = {
    "ret": sorted(
        bpy.ops.dancelm.generate_from_panel(
            "INVOKE_DEFAULT", True, **dict(button, frames=12, variations=1)
        )
    )
}
scene = bpy.context.scene
preview.update(
    use=scene.use_preview_range,
    start=scene.frame_preview_start,
    end=scene.frame_preview_end,
    scene_end_unchanged=scene.frame_end == end_before,
    current=scene.frame_current,
)
prefs.extend_range = "SCENE"
result["preview"] = preview

# --- progress: a run held at its third frame ------------------------------------------------
scene.use_preview_range = False
scene.frame_end = 24
prog = {
    "status_bar_hooked": addon.progress.draw_status_bar
    in getattr(bpy.types.STATUSBAR_HT_header.draw, "_draw_funcs", [])
}
job = addon.job.GenerationJob(
    scene,
    addon.job.Settings(
        armature="Armature",
        frames=90,
        model_path=args["model"],
        threads=1,
        controlled=["left_shoulder"],
    ),
)
tl = job.timeline
token = dn.CancelToken()
held, resume = threading.Event(), threading.Event()
outcome = {}


def on_progress(done, total):
    addon.progress.update(done, total)
    if done == 3:
        held.set()
        resume.wait(30)
    return True


def work():
    try:
        job.run(progress=on_progress, cancel=token)
        outcome["result"] = "finished"
    except dn.Cancelled:
        outcome["result"] = "cancelled"
    except Exception as e:
        outcome["result"] = f"error: {e}"


actions_before = sorted(a.name for a in bpy.data.actions)
addon.progress.begin(tl.model_frames, tl.frames, tl.step, token)
thread = threading.Thread(target=work)
thread.start()
prog["held"] = held.wait(120)
running_log = draw_all("running, frame 3")["DANCELM_PT_panel"]
prog["panel_progress"] = running_log["progress"]
prog["panel_labels"] = running_log["labels"]
prog["panel_props"] = running_log["props"]
prog["panel_buttons"] = [o.idname for o in running_log["operators"]]
prog["generate_button_hidden"] = "dancelm.generate_from_panel" not in prog["panel_buttons"]
prog["fraction"] = addon.progress.fraction()
prog["summary"] = addon.progress.summary()
prog["bar_percent"] = bpy.context.window_manager.dancelm_progress
status_log = {
    "labels": [],
    "label_icons": [],
    "props": [],
    "searches": [],
    "operators": [],
    "progress": [],
}
addon.progress.draw_status_bar(
    type("Header", (), {"layout": common.Recorder(status_log)})(), bpy.context
)
prog["status_bar"] = {
    "labels": status_log["labels"],
    "progress": status_log["progress"],
    "props": status_log["props"],
    "buttons": [o.idname for o in status_log["operators"]],
}
prog["cancel_ret"] = sorted(bpy.ops.dancelm.cancel_generation())
resume.set()
thread.join(120)
addon.progress.end()
prog["outcome"] = outcome.get("result")
prog["cancel_poll_after"] = bpy.ops.dancelm.cancel_generation.poll()
prog["unchanged"] = sorted(a.name for a in bpy.data.actions) == actions_before
prog["time_texts"] = [addon.progress.time_text(t) for t in (None, 0.2, 12.4, 75)]
result["progress"] = prog

# --- controlled keys outside the model's range ----------------------------------------------
PROMPT_END, FRAMES, SWITCH = 24, 24, 40
_, clamp = common.build_scene(
    addon, fps=30, prompt_end=PROMPT_END, control_end=PROMPT_END, name="Clamp"
)
pb = clamp.pose.bones["left_elbow"]
for f in (1, 12, PROMPT_END):
    common.key_rotation(pb, f, common.rot("Z", 0.1))
common.key_rotation(pb, SWITCH, common.rot("Z", 1.0))
for fc in addon.action_compat.action_fcurves(clamp.animation_data.action, clamp):
    if '"left_elbow"' in fc.data_path:
        for k in fc.keyframe_points:
            k.interpolation = "CONSTANT"
scene.frame_start, scene.frame_end = 1, PROMPT_END
job = addon.job.GenerationJob(
    scene,
    addon.job.Settings(
        armature="Clamp",
        frames=FRAMES,
        model_path=args["model"],
        threads=1,
        controlled=["left_elbow"],
        seed=1,
    ),
)
generated_times = job.timeline.control_times()[job.timeline.prompt_frames :]
clamped = {
    "warnings": list(job.warnings),
    "model_frames": len(generated_times),
    "expected_frames": sum(1 for t in generated_times if t >= SWITCH),
}
source = clamp.animation_data.action
job.run()
new = job.apply()[0]
src = {
    (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(source, clamp)
}
out = {(fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(new, clamp)}
attr, count = addon.rig_io.rotation_path(pb)
path = addon.rig_io.bone_path("left_elbow", attr)
gen = range(PROMPT_END + 1, PROMPT_END + FRAMES + 1)
clamped["keys_max_abs_diff"] = max(
    abs(out[(path, i)].evaluate(f) - src[(path, i)].evaluate(f)) for i in range(count) for f in gen
)
clamped["keyed_on_every_frame"] = all(
    set(range(PROMPT_END + 1, PROMPT_END + FRAMES + 1))
    <= {round(k.co[0]) for k in out[(path, i)].keyframe_points}
    for i in range(count)
)
clamped["max_angle_deg"] = math.degrees(max(abs(out[(path, 2)].evaluate(f)) for f in gen))
result["clamp"] = clamped

# --- the engine's confidence in the joint map, on a rig no preset names ----------------------
# A VRoid humanoid with two bones renamed to names that say nothing: the engine maps it by its
# hierarchy and rest pose, each joint below full confidence, the renamed ones lower still.
AVATAR_BONES = dict(rigs.VROID, left_hand="Bone.007", right_knee="Bone.012")
avatar = rigs.humanoid(addon, "Avatar", AVATAR_BONES, random.Random(5))
set_active(avatar)
s = bpy.context.scene.dancelm
s.show_mapping = True
engine = addon.mapping.detect(*addon.mapping_store.hierarchy(avatar))
confidence.update(
    rig_bones=AVATAR_BONES,
    engine={
        "method": engine.method,
        "bones": engine.bones,
        "confidence": engine.confidence,
        "reasons": engine.reasons,
    },
)
log = draw_all("Avatar, joint map (auto-detected)")["DANCELM_PT_rig_mapping"]
confidence["auto"] = joint_rows(log)
avatar.dancelm_rig_map.show_all = True
confidence["auto_why"] = joint_rows(
    draw_all("Avatar, joint map (auto-detected, why)")["DANCELM_PT_rig_mapping"]
)
# "Keep on armature", as the sub-panel's button calls it.
keep = common.button(log, "dancelm.rig_map_keep")
confidence["keep"] = [keep, sorted(bpy.ops.dancelm.rig_map_keep(**keep))]


def kept_entries(obj) -> dict:
    return {e.joint: [e.bone, e.confidence, e.reason] for e in obj.dancelm_rig_map.entries}


confidence["kept_entries"] = kept_entries(avatar)
confidence["kept"] = joint_rows(
    draw_all("Avatar, joint map (kept, all fields)")["DANCELM_PT_rig_mapping"]
)
# The animator picks the low-confidence hand's bone (the one the engine chose) and unmaps the
# right toes; both are kept in the .blend file.
for e in avatar.dancelm_rig_map.entries:
    if e.joint == "left_hand":
        e.bone = AVATAR_BONES["left_hand"]
    if e.joint == "right_foot":
        e.bone = ""
confidence["picked_entries"] = kept_entries(avatar)
confidence["picked"] = joint_rows(
    draw_all("Avatar, a bone picked, one unmapped")["DANCELM_PT_rig_mapping"]
)
blend = os.path.join(os.path.dirname(args["result"]), "avatar.blend")
bpy.ops.wm.save_as_mainfile(filepath=blend)
bpy.ops.wm.open_mainfile(filepath=blend)
avatar = bpy.data.objects["Avatar"]
set_active(avatar)
confidence["reloaded_entries"] = kept_entries(avatar)
confidence["reloaded"] = joint_rows(draw_all("Avatar, reopened")["DANCELM_PT_rig_mapping"])
reloaded = addon.mapping_store.mapping_for_object(avatar)
confidence["reloaded_mapping"] = {
    "source": reloaded.source,
    "bones": reloaded.bones,
    "confidence": reloaded.confidence,
    "reasons": reloaded.reasons,
}
result["confidence"] = confidence

result["texts"] = texts
result["cut"] = [t for t in texts if t["cut"]]
result["text_count"] = len(texts)
result["states"] = sorted({t["state"] for t in texts})
result["panels"] = sorted({t["panel"] for t in texts})
common.finish(args, result)
