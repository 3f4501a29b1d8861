"""Scenario: dancelm.generate_continuation end to end on rigs that are not SMPL-named, in
one Blender launch:

- "mixamo": a Mixamo-named rig in an A-pose with random rolls, under a rotated and scaled
  armature object, whose mapping is kept on the armature with one joint unmapped: the
  main panel shows that kept mapping, the run uses it (the action's metadata names it),
  every mapped bone is keyed over the generated range and the unmapped one is not, the
  source action is unchanged, and the controlled arm joints come back exactly as keyed
  (their bones' keys are the source's values), judged also on what Blender evaluates,
  read back through the native Retarget.
- "rigify": a generated Rigify rig keyed on its FK controls. First, runs that fail (an
  unknown genre, a model that fails to load, a write that fails half-way, a cancelled
  run) must leave every custom property, the action list and the source action exactly
  as they were. Then a good run: keys on the FK controls, the translation on the torso
  control, the limbs switched to FK in the same undo step, and the DEF- bones (what
  renders) follow: controlled joints as keyed, the DEF- pelvis on the result's
  translation. Undo puts the settings and the action back.
- "demo" (when a demo model is given): one short Mixamo run with it.
"""

import math
import os
import random

import bpy
import common
import numpy as np
import retarget_rigs as rigs
from mathutils import Matrix

args = common.arguments()
addon = common.install_addon(args["zip"])
dn = addon.native_loader.native()
store = addon.mapping_store
scene = bpy.context.scene
for o in list(scene.objects):
    bpy.data.objects.remove(o)
scene.render.fps, scene.render.fps_base = 30, 1.0
PROMPT_END, FRAMES = 24, int(args.get("frames", 24))
GENERATED = list(range(PROMPT_END + 1, PROMPT_END + FRAMES + 1))
CONTROLLED = ("left_shoulder", "left_elbow")
scene.frame_start, scene.frame_end = 1, PROMPT_END
result = {"blender": bpy.app.version_string}


def key_prompt(obj, mapping, body_bones, root_bone):
    """A prompt on the rig's own bones (frames 1..PROMPT_END: the body sways and bobs) and
    a gesture on the controlled joints' bones over the prompt and the generated range."""
    pose = obj.pose.bones
    for f in range(1, PROMPT_END + 1, 4):
        s = math.sin(f / 6.0)
        pose[root_bone].location = (0.05 * s, 0.02 * s, 0.03 * s)
        pose[root_bone].keyframe_insert("location", frame=f)
        for k, bone in enumerate(body_bones):
            common.key_rotation(pose[bone], f, common.rot("XYZ"[k % 3], 0.15 * s * (1 + k % 2)))
    for f in range(1, PROMPT_END + FRAMES + 7, 6):
        a = 0.9 * math.sin(f / 9.0)
        common.key_rotation(pose[mapping.bones["left_shoulder"]], f, common.rot("Y", 0.6 * a))
        common.key_rotation(pose[mapping.bones["left_elbow"]], f, common.rot("Z", 0.3 + 0.5 * a))


def run(obj, model, expect_ok=True, **extra):
    props = dict(
        armature=obj.name,
        frames=FRAMES,
        controlled=",".join(CONTROLLED),
        genre="salsa",
        seed=4,
        variations=2,
        model_path=model,
        threads=1,
    )
    props.update(extra)
    try:
        return {
            "ret": sorted(bpy.ops.dancelm.generate_continuation("EXEC_DEFAULT", True, **props)),
            "error": "",
        }
    except RuntimeError as e:  # the operator's ERROR report
        return {"ret": ["CANCELLED"], "error": str(e)}


def state(obj):
    return {
        "props": common.custom_properties(obj),
        "actions": sorted(a.name for a in bpy.data.actions),
        "assigned": obj.animation_data.action.name,
        "source": common.action_snapshot(addon, bpy.data.actions[f"{obj.name}.prompt"], obj),
    }


def read_keys(obj, mapping, action):
    """The action's keys over the generated range as a Clip (SMPL space), read before the
    run: channels without keys take the pose's value, which a run changes."""
    return addon.rig_io.RigIO(obj, mapping).read_clip(action, GENERATED, 30.0)


def judge_result(
    label, obj, mapping, judge_mapping, model, source, before, keys_in, judge_obj=None
):
    """What every good run must show (see the module notes)."""
    r = {
        "actions": sorted(a.name for a in bpy.data.actions),
        "assigned": obj.animation_data.action.name,
    }
    new = obj.animation_data.action
    r["metadata"] = dict(
        new["dancelm"].to_dict() if hasattr(new["dancelm"], "to_dict") else new["dancelm"]
    )
    r["source_unchanged"] = common.action_snapshot(addon, source, obj) == before
    rio = addon.rig_io.RigIO(obj, mapping)
    r["root_motion_bone"] = rio.root_motion_bone
    variations = [a for a in bpy.data.actions if a.name.startswith(f"{source.name}.dancelm.")]
    r["missing_keys"] = {}
    for action in variations:
        r["missing_keys"][action.name] = common.unkeyed_channels(
            addon, obj, action, store.keyed_bones(mapping), {rio.root_motion_bone}, GENERATED
        )
    unmapped = [b for b in args.get("unmapped_bones", {}).get(label, [])]
    r["unmapped_keyed"] = [
        b for b in unmapped if not common.unkeyed_channels(addon, obj, new, [b], set(), GENERATED)
    ]
    location_bones = set()
    for fc in addon.action_compat.action_fcurves(new, obj):
        if fc.data_path.endswith(".location") and any(
            k.co[0] > PROMPT_END + 0.5 for k in fc.keyframe_points
        ):
            location_bones.add(fc.data_path.split('"')[1])
    r["location_keyed_bones"] = sorted(location_bones)

    # Controlled joints, relative to their nearest joint the tokenizer keeps (a dropped
    # joint, e.g. a collar, folds into the joint below): the keys written, and what Blender
    # evaluates (constraints included) read back on the bones that render, both through the
    # native Retarget, against the input keys. On a plain hierarchy the whole rotation is
    # judged; on a generated Rigify rig the DEF- bones' direction (its DEF- limb bones
    # stretch towards their tweak controls: the twist renders through B-bones, not bones).
    tok = addon.models.load(model).tokenizer
    kept = set(tok.joints)
    spec = __import__("json").loads(tok.spec_json())
    values = np.asarray(tok.channel_values(keys_in))
    keys_out = rio.read_clip(new, GENERATED, 30.0)
    shown, _ = common.evaluated_clip(
        addon, judge_obj or obj, judge_mapping, GENERATED, 30.0, posed=obj
    )
    r["controlled"] = {}
    for joint in CONTROLLED:
        want, _ = common.kept_relative(keys_in, joint, kept)
        got, _ = common.kept_relative(keys_out, joint, kept)
        outside = [
            c["name"]
            for k, c in enumerate(spec["channels"])
            if c["name"].startswith(joint + ".")
            and (values[:, k].min() < c["lo"] or values[:, k].max() > c["hi"])
        ]
        seen, _ = common.kept_relative(shown, joint, kept)
        # Directions in the frame of the nearest generated joint above (the chest for an
        # arm): a controlled parent's frame would carry its DEF- bone's missing twist.
        _, want_dir = common.kept_relative(keys_in, joint, kept, skip=CONTROLLED)
        _, seen_dir = common.kept_relative(shown, joint, kept, skip=CONTROLLED)
        r["controlled"][joint] = {
            "keys_max_deg": float(common.angle_between(want, got).max()),
            "input_outside_model_range": outside,
            "shown_max_deg": float(common.angle_between(want, seen).max()),
            "shown_vs_keys_max_deg": float(common.angle_between(got, seen).max()),
            "shown_direction_max_deg": float(
                np.degrees(np.arccos(np.clip(np.sum(want_dir * seen_dir, axis=1), -1, 1))).max()
            ),
            "bound_deg": common.quantization_bound_deg(addon, model, joint),
            # The direction turns with every controlled joint from the frame's joint down.
            "direction_bound_deg": sum(
                common.quantization_bound_deg(addon, model, c)
                for c in CONTROLLED
                if c == joint or c in common.smpl_ancestors(joint)
            ),
        }
    # Exactly as keyed: the rotation keys of the controlled joints' bones (and of the dropped
    # joints folded into them, e.g. a collar) are the source action's values, channel by
    # channel, on every generated frame.
    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    exact_bones = []
    for j in addon.controls.joints_kept_as_keyed(CONTROLLED, kept, names, parents):
        if j in mapping.bones:
            exact_bones += [mapping.bones[j]] + list(mapping.chains.get(j, []))
    src = {
        (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(source, obj)
    }
    out = {
        (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(new, obj)
    }
    worst = 0.0
    for bone in exact_bones:
        attr, count = addon.rig_io.rotation_path(obj.pose.bones[bone])
        path = addon.rig_io.bone_path(bone, attr)
        static = tuple(getattr(obj.pose.bones[bone], attr))
        for i in range(count):
            for f in GENERATED:
                want = src[(path, i)].evaluate(f) if (path, i) in src else static[i]
                worst = max(worst, abs(out[(path, i)].evaluate(f) - want))
    r["exact_bones"] = exact_bones
    r["exact_keys_max_abs_diff"] = worst
    generated_joints = [
        j for j in judge_mapping.bones if j in mapping.bones and j not in CONTROLLED and j in kept
    ]
    moved = common.smpl_local_angles(keys_in, keys_out, generated_joints)
    r["uncontrolled_max_change_deg"] = float(max(v.max() for v in moved.values()))
    # Every bone renders where the keys point it (mean cosine >= 0.995 per bone),
    # judged where both mappings name the bone's end (not a wrist of a rig without hands).
    judged = [
        j
        for j in judge_mapping.bones
        if j in mapping.bones and common.primary_child(j) in mapping.bones
    ]
    r["shown_cosines"] = common.bone_direction_cosines(keys_out, shown, judged)
    # The translation renders where the keys put it (the pelvis's place on the shown bones).
    r["shown_trans_max_err_m"] = float(
        np.abs(np.asarray(shown.trans) - np.asarray(keys_out.trans)).max()
    )
    r["trans_range_m"] = float(np.ptp(np.asarray(keys_out.trans), axis=0).max())
    r["judged_on"] = judge_mapping.preset
    return r


rng = random.Random(7)
model = args["model"]

# --- Mixamo, A-pose, rotated and scaled object, a kept mapping with one joint unmapped ---------
mw = (
    Matrix.Translation((0.5, -1.0, 0.0))
    @ Matrix.Rotation(math.radians(70), 4, "Z")
    @ Matrix.Scale(1.2, 4)
)
mix = rigs.mixamo(addon, "Mixamo", rng, arm_down_deg=45, matrix_world=mw)
for pb in mix.pose.bones:  # other rotation modes than quaternions, too
    if pb.name.endswith("ForeArm"):
        pb.rotation_mode = "XZY"
assert bpy.ops.dancelm.rig_map_keep(armature="Mixamo", preset="Mixamo") == {"FINISHED"}
for e in mix.dancelm_rig_map.entries:
    if e.joint == "right_hand":
        unmapped = e.bone
        e.bone = ""  # the animator leaves the right hand's bone alone
mix_map = store.mapping_for_object(mix)
mix.animation_data_create()
mix.animation_data.action = bpy.data.actions.new("Mixamo.prompt")
key_prompt(
    mix,
    mix_map,
    [
        mix_map.bones[j]
        for j in (
            "pelvis",
            "spine1",
            "spine3",
            "right_shoulder",
            "right_elbow",
            "left_knee",
            "right_hip",
        )
    ],
    mix_map.bones["pelvis"],
)
args.setdefault("unmapped_bones", {})["mixamo"] = [unmapped]

scene.dancelm.armature = mix
scene.dancelm.show_mapping = True
main = common.draw_panel(addon.panel.DANCELM_PT_panel)
tools = common.draw_panel(addon.mapping_panel.DANCELM_PT_rig_mapping)
result["panel"] = {
    "labels": main["labels"],
    "searches": main["searches"],
    "tools_labels": tools["labels"],
    "tools_searches": tools["searches"],
    "tools_operators": [o.idname for o in tools["operators"]],
}

source = mix.animation_data.action
before = common.action_snapshot(addon, source, mix)
keys_in = read_keys(mix, mix_map, source)
out = run(mix, model)
out.update(judge_result("mixamo", mix, mix_map, mix_map, model, source, before, keys_in))
result["mixamo"] = out
mix.hide_set(True)

# --- a generated Rigify rig, keyed on its FK controls -------------------------------------------
rigs.enable_rigify()
meta = rigs.metarig("metarig")
rig = rigs.generate_rigify(meta)
rig.name = "Rigify"
meta.hide_set(True)
fk_map = store.mapping_for_object(rig)
# The DEF- bones as a plain hierarchy (the generated rig parents them through other bones):
# the rig's evaluated DEF- pose is read on it.
deform = rigs.def_skeleton(rig, meta, name="RigifyDEF")
deform.hide_set(True)
def_map = store.mapping_for_object(deform)
rig.animation_data_create()
rig.animation_data.action = bpy.data.actions.new("Rigify.prompt")
key_prompt(
    rig,
    fk_map,
    [
        fk_map.bones[j]
        for j in (
            "pelvis",
            "spine1",
            "spine3",
            "right_shoulder",
            "right_elbow",
            "left_knee",
            "right_hip",
        )
    ],
    "torso",
)
rigify = {
    "preset": fk_map.preset,
    "settings_before": {
        f"{b}[{p}]": rig.pose.bones[b][p] for b, props in fk_map.settings.items() for p in props
    },
}

garbage = os.path.join(os.path.dirname(args["result"]), "garbage.safetensors")
with open(garbage, "wb") as f:
    f.write(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all")
failures = {}
start = state(rig)
failures["unknown_genre"] = run(rig, model, genre="polka")
failures["unknown_genre"]["unchanged"] = state(rig) == start
failures["model_fails_to_load"] = run(rig, garbage)
failures["model_fails_to_load"]["unchanged"] = state(rig) == start

# A write that fails after the first variation is written: nothing of it may stay.
original_write = addon.rig_io.RigIO.write_clip_steps  # what the job writes with
calls = []


def failing_write(self, *a, **k):
    calls.append(1)
    if len(calls) == 2:
        raise ValueError("simulated failure while writing variation 2")
    return original_write(self, *a, **k)


addon.rig_io.RigIO.write_clip_steps = failing_write
try:
    failures["write_fails"] = run(rig, model)
finally:
    addon.rig_io.RigIO.write_clip_steps = original_write
failures["write_fails"]["write_calls"] = len(calls)
failures["write_fails"]["unchanged"] = state(rig) == start

# A cancelled run (what ESC does): the job stops in the sampler, apply never runs.
job = addon.job.GenerationJob(
    scene, addon.job.Settings(armature=rig.name, frames=FRAMES, model_path=model, threads=1)
)
token = dn.CancelToken()
token.cancel()
try:
    job.run(cancel=token)
    failures["cancelled"] = {"ret": ["FINISHED"], "error": ""}
except dn.Cancelled:
    failures["cancelled"] = {"ret": ["CANCELLED"], "error": "cancelled"}
failures["cancelled"]["unchanged"] = state(rig) == start
rigify["failures"] = failures

source = rig.animation_data.action
before = common.action_snapshot(addon, source, rig)
keys_in = read_keys(rig, fk_map, source)
bpy.ops.ed.undo_push(message="before DanceLM")
good = run(rig, model)
rig = bpy.data.objects["Rigify"]  # Python references do not survive undo steps
source = bpy.data.actions["Rigify.prompt"]
good["settings_after"] = {
    k: rig.pose.bones[k.split("[")[0]][k.split("[")[1][:-1]] for k in rigify["settings_before"]
}
good.update(
    judge_result(
        "rigify",
        rig,
        fk_map,
        def_map,
        model,
        source,
        before,
        keys_in,
        judge_obj=bpy.data.objects["RigifyDEF"],
    )
)
bpy.ops.ed.undo()
rig = bpy.data.objects["Rigify"]
scene = bpy.context.scene
good["after_undo"] = state(rig) == start
rigify["good"] = good
result["rigify"] = rigify

# --- the demo model, when there is one: one short run on the Mixamo rig --------------------------
demo = args.get("demo_model")
if demo and os.path.isfile(demo):
    mix = bpy.data.objects["Mixamo"]
    rig.hide_set(True)
    mix.hide_set(False)
    for a in [a for a in bpy.data.actions if ".dancelm." in a.name and a.name.startswith("Mixamo")]:
        bpy.data.actions.remove(a)
    source = bpy.data.actions["Mixamo.prompt"]
    addon.action_compat.assign_action(mix, source)
    scene.frame_set(1)
    before = common.action_snapshot(addon, source, mix)
    keys_in = read_keys(mix, mix_map, source)
    out = run(mix, demo, variations=1)
    out.update(judge_result("mixamo", mix, mix_map, mix_map, demo, source, before, keys_in))
    result["demo"] = out
common.finish(args, result)
