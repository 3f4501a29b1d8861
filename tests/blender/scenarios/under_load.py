"""Scenario: the operator's result is written in steps, and a cancel at any point loses
nothing.

- A run of several variations written through GenerationJob.apply_steps (as the modal
  operator does on its timer's ticks): one step per variation's result and one per
  variation's keys, the last one ending the run; the same actions and keys as apply()
  gives in one go.
- Closing the steps half-way through the keys (ESC while writing): the new actions are
  removed and the armature keeps its action; the scene's actions are as before.
- A cancel from the sampler's progress callback during the prompt's window refill (at 64
  variations a window of the frame-level model fills in chunks of 16 frames): the run ends
  before its first frame.
- bvh_out naming a folder: refused before the work, naming the path.
"""

import os

import bpy
import common
import numpy as np

args = common.arguments()
addon, dn, prefs = common.install_with_model(args)
scene, obj = common.build_scene(addon, fps=30, prompt_end=40, control_end=40, name="Armature")
job_module = addon.job
VARIATIONS, FRAMES = 3, 12


def settings(**kw):
    s = dict(armature="Armature", frames=FRAMES, variations=VARIATIONS, seed=5, threads=1)
    s.update(kw)
    return job_module.Settings(**s)


def new_job(**kw):
    return job_module.GenerationJob(scene, settings(**kw), args["model"], 1)


def action_names():
    return sorted(a.name for a in bpy.data.actions)


def keys_of(actions):
    out = []
    for a in actions:
        for fc in addon.action_compat.action_fcurves(a, obj):
            co = np.zeros(2 * len(fc.keyframe_points))
            fc.keyframe_points.foreach_get("co", co)
            out.append((fc.data_path, fc.array_index, co.tolist()))
    return sorted(out)


result = {}
before = action_names()
source = obj.animation_data.action

# All at once (apply), then undone by hand, as the reference.
job = new_job()
job.run()
at_once = job.apply()
reference = keys_of(at_once)
for a in at_once:
    bpy.data.actions.remove(a)
obj.animation_data.action = source

# In steps.
job = new_job()
job.run()
steps = list(job.apply_steps())
result["steps"] = [list(s[:1]) + [s[1], s[2]] for s in steps]
result["same_keys_in_steps"] = keys_of(job.actions) == reference
result["assigned_first"] = obj.animation_data.action == job.actions[0]
for a in job.actions:
    bpy.data.actions.remove(a)
obj.animation_data.action = source

# Closed half-way through the keys.
job = new_job()
job.run()
steps = job.apply_steps()
seen = []
for s in steps:
    seen.append(s)
    if s[0] == "writing keys":
        break
steps.close()
result["closed_after"] = [list(s) for s in seen]
result["actions_after_close"] = action_names() == before
result["action_kept"] = obj.animation_data.action == source

# A cancel while the prompt fills the window, before any frame.
calls = []


def progress(done, total):
    calls.append(done)
    return done > 0  # False during the refill (no frame done yet): cancel


job = new_job(variations=64, frames=5)
try:
    job.run(progress=progress)
    result["refill_cancel"] = "finished"
except dn.Cancelled:
    result["refill_cancel"] = "cancelled"
result["refill_calls"] = calls

# bvh_out naming a folder.
folder = os.path.join(os.path.dirname(args["result"]), "out.bvh")
os.makedirs(folder, exist_ok=True)
try:
    new_job(bvh_out=folder)
    result["bvh_out_folder"] = ""
except job_module.JobError as e:
    result["bvh_out_folder"] = str(e)
common.finish(args, result)
