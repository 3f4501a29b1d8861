"""Scenario: faults in "Generate continuation" lose nothing.

- An exception injected at each stage of the operator (reading the rig's keys, sampling,
  writing the actions, assigning the result; monkeypatched stage functions of the add-on):
  the scene and every action stay exactly as they were, and the run adds at most one undo
  step (counted between two marker steps).
- Cancelling a long generation at random points (from its progress callback, and from
  another thread through its CancelToken, as ESC does): the scene is unchanged, and a full
  run afterwards gives the same motion as before the cancels.
- A second "Generate continuation" while one runs (in a thread, as the modal operator runs
  it) is refused with a message, and the first run's result equals the same run alone.
- Corrupt and truncated model files in the add-on's preferences: the panel shows the error
  naming the file and the problem, the operator reports it, and Blender keeps working.
"""

import json
import os
import random
import struct
import threading

import bpy
import common
import numpy as np

args = common.arguments()
addon, dn, prefs = common.install_with_model(args)
scene, obj = common.build_scene(addon, fps=30, prompt_end=24, control_end=96, name="Armature")
scene.dancelm.armature = obj
# The sidebar is drawn before anyone clicks Generate; drawing it reads the armature's
# dancelm_rig_map settings, which makes Blender store their defaults on the object. Every
# snapshot below is taken after that, as in the UI.
common.draw_panel(addon.panel.DANCELM_PT_panel)
MARKER = "dancelm_fault_marker"


def state() -> str:
    """Everything a run could touch, as one string: every ID's name per data collection,
    every action's F-curves with all keyframe data, each object's assigned action, pose,
    rotation modes and custom properties, and the scene's frame settings. The pose is read
    after evaluating the current frame, so it is the assigned action's, not whatever an
    earlier step left unevaluated."""
    bpy.context.scene.frame_set(bpy.context.scene.frame_current)
    out = {
        "ids": {
            attr: sorted(i.name for i in getattr(bpy.data, attr))
            for attr in (
                "actions",
                "objects",
                "armatures",
                "meshes",
                "materials",
                "collections",
                "scenes",
                "texts",
            )
        },
        "frame": [scene.frame_current, scene.frame_start, scene.frame_end, scene.render.fps],
    }
    for o in bpy.data.objects:
        ad = o.animation_data
        out["assigned:" + o.name] = (
            ad.action.name if ad is not None and ad.action is not None else None
        )
        if o.type == "ARMATURE":
            out["pose:" + o.name] = [
                [
                    pb.name,
                    pb.rotation_mode,
                    list(pb.location),
                    list(pb.rotation_quaternion),
                    list(pb.rotation_euler),
                    list(pb.rotation_axis_angle),
                    list(pb.scale),
                ]
                for pb in o.pose.bones
            ]
            out["props:" + o.name] = common.custom_properties(o)
    for a in bpy.data.actions:
        users = [o for o in bpy.data.objects if o.animation_data and o.animation_data.action == a]
        out["action:" + a.name] = [
            common.action_snapshot(addon, a, users[0] if users else obj),
            a.use_fake_user,
            sorted(a.keys()),
        ]
    return json.dumps(out, sort_keys=True, default=str)


def changes(before: str, after: str) -> list:
    """The parts of state() that differ, for the report."""
    a, b = json.loads(before), json.loads(after)
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def undo_steps_added(run) -> int:
    """How many undo steps `run` adds: it runs after two marker steps (the marker property
    0, then 1); undoing walks back through its steps until the marker reads 0."""
    bpy.context.scene[MARKER] = 0
    bpy.ops.ed.undo_push(message="marker 0")
    bpy.context.scene[MARKER] = 1
    bpy.ops.ed.undo_push(message="marker 1")
    run()
    for undos in range(1, 5):
        bpy.ops.ed.undo()
        if bpy.context.scene.get(MARKER) == 0:
            return undos - 1
    return 4


def rebind():
    """Python references do not survive undo: look everything up again."""
    global scene, obj
    scene = bpy.context.scene
    obj = bpy.data.objects["Armature"]


PROPS = dict(
    armature="Armature",
    frames=30,
    controlled="left_shoulder,left_elbow",
    genre="salsa",
    seed=3,
    variations=2,
    threads=1,
)
result = {}


# --- 1. an exception at each stage ---------------------------------------------------------
class Injected(RuntimeError):
    pass


def failing(label, after_calls=0):
    calls = []

    def fail(*a, **k):
        calls.append(1)
        if len(calls) > after_calls:
            raise Injected(f"injected fault: {label}")
        return original[label](*a, **k)

    return fail


STAGES = {  # label -> (owner, attribute, calls that succeed first)
    "reading keys": (addon.rig_io.RigIO, "read_clip", 0),
    "reading the controlled keys": (addon.rig_io.RigIO, "read_clip", 1),
    "sampling": (addon.job.GenerationJob, "run", 0),
    "writing the first action": (addon.rig_io.RigIO, "write_clip_steps", 0),
    "writing the second action": (addon.rig_io.RigIO, "write_clip_steps", 1),
    "rig settings": (addon.mapping_store, "apply_rig_settings", 0),
    "assigning the result": (addon.job, "assign_action", 0),
    "writing the BVH": (dn, "write_bvh", 0),
}
original = {label: getattr(owner, attr) for label, (owner, attr, _) in STAGES.items()}
bvh_out = os.path.join(os.path.dirname(args["result"]), "faults.bvh")
faults = {}
for label, (owner, attr, ok_calls) in STAGES.items():
    rebind()
    before = state()
    outcome = {}

    def run_faulted():
        setattr(owner, attr, failing(label, ok_calls))
        try:
            ret = bpy.ops.dancelm.generate_continuation(
                "EXEC_DEFAULT", True, bvh_out=bvh_out, **PROPS
            )
            outcome.update(raised=False, ret=sorted(ret), message="")
        except RuntimeError as e:
            outcome.update(raised=True, message=str(e))
        finally:
            setattr(owner, attr, original[label])
        rebind()
        after = state()
        outcome["unchanged"] = after == before
        outcome["changes"] = changes(before, after)

    outcome["undo_steps"] = undo_steps_added(run_faulted)
    faults[label] = outcome
result["faults"] = faults
rebind()
result["left_no_action"] = sorted(a.name for a in bpy.data.actions)

# --- 2. cancelling at random points --------------------------------------------------------
rng = random.Random(args.get("seed", 0))
settings = addon.job.Settings(
    armature="Armature",
    frames=90,
    controlled=["left_shoulder", "left_elbow"],
    conditions={"genre": "salsa"},
    seed=7,
    variations=2,
    model_path=args["model"],
    threads=1,
)


def results_of(job):
    return [np.asarray(c.rotations).tolist() + np.asarray(c.trans).tolist() for c in job.results]


reference = addon.job.GenerationJob(scene, settings)
reference.run()
cancels = []
before = state()
total = reference.timeline.model_frames
for _trial in range(4):
    job = addon.job.GenerationJob(scene, settings)
    stop_after = rng.randint(1, total - 1)
    calls = []
    try:
        job.run(progress=lambda done, all_: calls.append(done) or len(calls) < stop_after)
        outcome = "finished"
    except dn.Cancelled:
        outcome = "cancelled"
    cancels.append(
        {
            "how": f"progress callback, call {stop_after} of {total}",
            "outcome": outcome,
            "unchanged": state() == before,
        }
    )
for _trial in range(4):
    job = addon.job.GenerationJob(scene, settings)
    token = dn.CancelToken()
    delay = rng.uniform(0.0, 0.4)
    timer = threading.Timer(delay, token.cancel)
    timer.start()
    try:
        job.run(cancel=token)
        outcome = "finished"
    except dn.Cancelled:
        outcome = "cancelled"
    timer.join()
    cancels.append(
        {
            "how": f"CancelToken from another thread after {delay:.2f} s",
            "outcome": outcome,
            "unchanged": state() == before,
        }
    )
again = addon.job.GenerationJob(scene, settings)
again.run()
result["cancels"] = cancels
result["same_motion_after_cancels"] = results_of(again) == results_of(reference)
result["generation_frames"] = total

# --- 3. a second "Generate continuation" while one runs ------------------------------------
status = addon.operators.status
first = addon.job.GenerationJob(
    scene, addon.job.Settings(**{**settings.__dict__, "seed": 11, "frames": 45})
)
alone = addon.job.GenerationJob(
    scene, addon.job.Settings(**{**settings.__dict__, "seed": 11, "frames": 45})
)
in_flight, release = threading.Event(), threading.Event()


def gated(done, all_):
    in_flight.set()
    release.wait()
    return True


status.update(
    running=True, done=0, total=first.timeline.model_frames, message=""
)  # as invoke() does
worker = threading.Thread(target=lambda: first.run(progress=gated))
worker.start()
in_flight.wait(60)
second = {}
before = state()
for how in ("INVOKE_DEFAULT", "EXEC_DEFAULT"):
    try:
        ret = bpy.ops.dancelm.generate_continuation(how, **PROPS)
        second[how] = {"refused": False, "ret": sorted(ret), "message": ""}
    except RuntimeError as e:
        second[how] = {"refused": True, "message": str(e)}
    second[how]["unchanged"] = state() == before
release.set()
worker.join()
status.update(running=False)
# The same run with nothing beside it (prepared from the same keys, before first applies).
alone.run()
first_actions = first.apply()  # what the modal operator does when its thread ends
result["second_while_running"] = second
result["first_result_as_if_alone"] = results_of(first) == results_of(alone)
result["first_actions"] = [a.name for a in first_actions]

# --- 4. corrupt and truncated model files in the preferences -------------------------------
folder = os.path.dirname(args["result"])
good = open(args["model"], "rb").read()
(header_length,) = struct.unpack("<Q", good[:8])
header = json.loads(good[8 : 8 + header_length])
config = json.loads(header["__metadata__"]["model_config"])
lying = dict(
    header,
    __metadata__=dict(
        header["__metadata__"],
        model_config=json.dumps(dict(config, n_layer=80000, n_embd=1024, n_head=16)),
    ),
)
lying_text = json.dumps(lying).encode()
bad_models = {
    "truncated.safetensors": good[: len(good) // 2],
    "truncated_header.safetensors": good[:100],
    "garbage.safetensors": bytes(random.Random(1).getrandbits(8) for _ in range(4096)),
    "empty.safetensors": b"",
    "claims_a_trillion.safetensors": struct.pack("<Q", len(lying_text))
    + lying_text
    + good[8 + header_length :],
}
models = {}
for name, data in bad_models.items():
    path = os.path.join(folder, name)
    with open(path, "wb") as f:
        f.write(data)
    prefs.model_path = path
    rebind()
    before = state()
    drawn = [
        common.draw_panel(addon.panel.DANCELM_PT_panel)["labels"] for _ in range(2)
    ]  # redraws too
    try:
        ret = bpy.ops.dancelm.generate_continuation(**PROPS)
        run = {"raised": False, "ret": sorted(ret), "message": ""}
    except RuntimeError as e:
        run = {"raised": True, "message": str(e)}
    after = state()
    models[name] = {
        "panel": drawn[0],
        "panel_again": drawn[1] == drawn[0],
        "run": run,
        "unchanged": after == before,
        "changes": changes(before, after),
    }
result["bad_models"] = models
prefs.model_path = args["model"]
ret = bpy.ops.dancelm.generate_continuation(**PROPS)
result["good_after"] = sorted(ret)
result["panel_after"] = common.draw_panel(addon.panel.DANCELM_PT_panel)["labels"]
common.finish(args, result)
