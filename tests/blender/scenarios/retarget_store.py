"""Scenario: a Mixamo rig's detected mapping is kept on the armature, edited (one joint
unmapped, in place on), saved to JSON with the operator, survives saving and reopening the
.blend file, loads onto another rig from the JSON, and bad JSON is a clear error; the
main panel shows the kept mapping, per joint."""

import json
import os
import random

import blender_addon
import bpy
import common
import retarget_rigs as rigs

args = common.arguments()
addon = blender_addon.checkout_addon()
addon.register()
store = addon.mapping_store
folder = args["folder"]
result = {}
for o in list(bpy.context.scene.objects):
    bpy.data.objects.remove(o)
rng = random.Random(3)
obj = rigs.mixamo(addon, "MixRig", rng)
other = rigs.mixamo(addon, "Other", rng, arm_down_deg=30)
result["detected"] = store.mapping_for_object(obj).summary()

assert bpy.ops.dancelm.rig_map_keep(armature="MixRig", preset="AUTO") == {"FINISHED"}
s = obj.dancelm_rig_map
for e in s.entries:
    if e.joint == "neck":
        e.bone = ""  # the animator unmaps a joint
    if e.joint == "spine3":
        result["edited_bone"] = e.bone
s.in_place = True
m = store.mapping_for_object(obj)
result["kept_source"] = m.source
result["before_reload"] = addon.mapping.to_dict(m)
path = os.path.join(folder, "mixrig_map.json")
assert bpy.ops.dancelm.rig_map_save(armature="MixRig", filepath=path) == {"FINISHED"}

blend = os.path.join(folder, "kept.blend")
bpy.ops.wm.save_as_mainfile(filepath=blend)
bpy.ops.wm.open_mainfile(filepath=blend)
obj = bpy.data.objects["MixRig"]
result["after_reload"] = addon.mapping.to_dict(store.mapping_for_object(obj))

assert bpy.ops.dancelm.rig_map_load(armature="Other", filepath=path) == {"FINISHED"}
other_mapping = store.mapping_for_object(bpy.data.objects["Other"])
result["json_loaded_onto_other"] = addon.mapping.to_dict(other_mapping)["joints"]

bad = json.load(open(path))
bad["joints"]["neck"] = {"bone": "not_a_bone"}
try:
    addon.mapping.from_dict(bad, [b.name for b in obj.data.bones])
except ValueError as e:
    result["bad_bone_error"] = str(e)
bad["joints"]["neck"] = {"bone": "mixamorig:Neck"}
bad["root_motion"] = "mixamorig:Hips"
round_trip = addon.mapping.from_dict(bad, [b.name for b in obj.data.bones])
result["root_motion_round_trip"] = addon.mapping.to_dict(round_trip)["root_motion"]
bad["root_motion"] = "no_such_control"
try:
    addon.mapping.from_dict(bad, [b.name for b in obj.data.bones])
except ValueError as e:
    result["bad_root_motion_error"] = str(e)
try:
    addon.mapping.from_dict({"joints": {}}, None)
except ValueError as e:
    result["bad_format_error"] = str(e)


# The main panel shows the kept mapping (the one generation uses) in one line; the Rig
# mapping sub-panel shows it per joint, editable.
bpy.context.scene.dancelm.armature = obj
bpy.context.scene.dancelm.show_mapping = True
result["panel_labels"] = common.draw_panel(addon.panel.DANCELM_PT_panel)["labels"]
drawn = common.draw_panel(addon.mapping_panel.DANCELM_PT_rig_mapping)
result["mapping_labels"] = drawn["labels"]
result["mapping_searches"] = drawn["searches"]
common.finish(args, result)
