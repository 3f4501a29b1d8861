"""Scenario: a Mixamo rig's detected mapping is kept on the armature, edited (one joint
unmapped, in place on), saved to JSON with the operator, survives saving and reopening the
.blend file, loads onto another rig from the JSON, and bad JSON is a clear error; the
mapping panel shows the kept mapping's count."""
import json
import os
import random
import sys
from types import SimpleNamespace

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bpy  # noqa: E402

import common  # noqa: E402
import retarget_rigs as rigs  # noqa: E402

args = common.arguments()
sys.path.insert(0, args["addon_parent"])
import dancelm as addon  # noqa: E402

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
result["before_reload"] = store.to_dict(m)
path = os.path.join(folder, "mixrig_map.json")
assert bpy.ops.dancelm.rig_map_save(armature="MixRig", filepath=path) == {"FINISHED"}

blend = os.path.join(folder, "kept.blend")
bpy.ops.wm.save_as_mainfile(filepath=blend)
bpy.ops.wm.open_mainfile(filepath=blend)
obj = bpy.data.objects["MixRig"]
result["after_reload"] = store.to_dict(store.mapping_for_object(obj))

assert bpy.ops.dancelm.rig_map_load(armature="Other", filepath=path) == {"FINISHED"}
result["json_loaded_onto_other"] = store.to_dict(store.mapping_for_object(bpy.data.objects["Other"]))["joints"]

bad = json.load(open(path))
bad["joints"]["neck"] = {"bone": "not_a_bone"}
try:
    store.from_dict(bad, [b.name for b in obj.data.bones])
except ValueError as e:
    result["bad_bone_error"] = str(e)
try:
    store.from_dict({"joints": {}}, None)
except ValueError as e:
    result["bad_format_error"] = str(e)


class Recorder:
    def __init__(self, log):
        self.log = log

    def _child(self, *a, **k):
        return Recorder(self.log)

    row = column = box = _child

    def label(self, text="", **k):
        self.log.append(text)

    def prop(self, *a, **k):
        pass

    prop_search = prop

    def operator(self, *a, **k):
        return SimpleNamespace()


labels = []
context = SimpleNamespace(scene=SimpleNamespace(dancelm=SimpleNamespace(armature=obj)), active_object=obj)
addon.mapping_panel.DANCELM_PT_rig_mapping.draw(SimpleNamespace(layout=Recorder(labels)), context)
result["panel_labels"] = labels
common.finish(args, result)
