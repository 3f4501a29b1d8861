"""Shared by the scenario scripts that tests/blender runs inside Blender (the `blender`
executable, or Python with the bpy module). A scenario gets one JSON argument (after '--'
under Blender) and writes its findings as JSON to the path in its "result" key; the pytest
side asserts on them."""
from __future__ import annotations

import json
import math
import sys

import numpy as np

import bpy


def arguments() -> dict:
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    return json.loads(argv[0])


def finish(args: dict, result: dict) -> None:
    with open(args["result"], "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1, default=float)
    sys.modules.pop("__mp_main__", None)


def install_addon(zip_path: str):
    """Installs the zip as a user add-on and enables it; returns the add-on's package."""
    import importlib

    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="dancelm")
    return importlib.import_module("dancelm")


def install_with_model(args: dict):
    """install_addon(args["zip"]) with the preferences set to args["model"] on one thread;
    returns (the add-on's package, its native module, its preferences)."""
    addon = install_addon(args["zip"])
    prefs = bpy.context.preferences.addons["dancelm"].preferences
    prefs.model_path = args["model"]
    prefs.threads = 1
    return addon, addon.native_loader.native(), prefs


def key_rotation(pb, frame: int, matrix) -> None:
    """Keys a pose bone's rotation (any mode) to a 3x3 rotation matrix."""
    from mathutils import Matrix

    m = Matrix([list(r) for r in matrix])
    if pb.rotation_mode == "QUATERNION":
        pb.rotation_quaternion = m.to_quaternion()
        pb.keyframe_insert("rotation_quaternion", frame=frame)
    elif pb.rotation_mode == "AXIS_ANGLE":
        axis, angle = m.to_quaternion().to_axis_angle()
        pb.rotation_axis_angle = (angle, *axis)
        pb.keyframe_insert("rotation_axis_angle", frame=frame)
    else:
        pb.rotation_euler = m.to_euler(pb.rotation_mode)
        pb.keyframe_insert("rotation_euler", frame=frame)


def rot(axis, angle):
    from mathutils import Matrix

    return [list(r) for r in Matrix.Rotation(angle, 3, axis)]


# Bones put in other rotation modes, so reading and writing cover every mode.
ROTATION_MODES = {"left_elbow": "XYZ", "right_elbow": "ZXY", "right_shoulder": "AXIS_ANGLE",
                  "spine3": "YZX", "left_knee": "ZYX"}
CONTROLLED = ("left_shoulder", "left_elbow")


def build_scene(addon, fps: int = 30, prompt_end: int = 24, control_end: int = 72, name: str = "Armature"):
    """An SMPL-named rig with a keyed prompt (frames 1..prompt_end: hips sway, spine and
    right arm move, knees bend) and a left-arm gesture keyed over 1..control_end."""
    scene = bpy.context.scene
    for o in [o for o in scene.objects if o.type in {"MESH", "LIGHT", "CAMERA"}]:
        bpy.data.objects.remove(o)  # the start-up file's cube, light and camera
    bpy.context.view_layer.update()
    scene.render.fps, scene.render.fps_base = fps, 1.0
    scene.frame_start, scene.frame_end = 1, prompt_end
    obj = addon.smpl_rig.create_smpl_armature(name)
    for bone, mode in ROTATION_MODES.items():
        obj.pose.bones[bone].rotation_mode = mode
    pose = obj.pose.bones
    for f in range(1, prompt_end + 1, 4):
        s = math.sin(f / 6.0)
        pose["pelvis"].location = (0.05 * s, 0.0, 0.02 * s)
        pose["pelvis"].keyframe_insert("location", frame=f)
        key_rotation(pose["pelvis"], f, rot("Z", 0.2 * s))
        key_rotation(pose["spine3"], f, rot("X", 0.15 * s))
        key_rotation(pose["right_shoulder"], f, rot("Y", -0.5 - 0.3 * s))
        key_rotation(pose["right_elbow"], f, rot("Z", -0.4 * s))
        key_rotation(pose["left_knee"], f, rot("X", 0.3 + 0.2 * s))
    for f in range(1, control_end + 1, 6):
        a = 0.9 * math.sin(f / 9.0)
        key_rotation(pose["left_shoulder"], f, rot("Y", 0.6 * a))
        key_rotation(pose["left_elbow"], f, rot("Z", 0.3 + 0.5 * a))
    return scene, obj


def action_snapshot(addon, action, obj) -> list:
    """Every F-curve of an action with all keyframe data, for exact comparison."""
    out = []
    for fc in addon.action_compat.action_fcurves(action, obj):
        n = len(fc.keyframe_points)
        data = {}
        for attr in ("co", "handle_left", "handle_right"):
            a = np.empty(2 * n)
            fc.keyframe_points.foreach_get(attr, a)
            data[attr] = a.tolist()
        data["interpolation"] = [k.interpolation for k in fc.keyframe_points]
        data["handle_types"] = [(k.handle_left_type, k.handle_right_type) for k in fc.keyframe_points]
        out.append([fc.data_path, fc.array_index, fc.group.name if fc.group else "", data])
    return sorted(out, key=lambda e: (e[0], e[1]))


def local_matrices(addon, obj, action, bone: str, frames) -> np.ndarray:
    """(T,3,3) local rotation of a bone evaluated through an action at frames."""
    rig = addon.rig_io.RigIO(obj, addon.mapping.detect([b.name for b in obj.data.bones]))
    _, local = rig.read_motion(action, frames)
    return local[:, rig.names.index(bone)]


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angles (degrees) between stacks of rotation matrices."""
    r = np.einsum("tji,tjk->tik", a, b)
    c = np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(c))


def custom_properties(obj) -> str:
    """Every custom property of the object and its pose bones, as one comparable string."""
    def plain(v):
        return v.to_list() if hasattr(v, "to_list") else (v.to_dict() if hasattr(v, "to_dict") else v)
    out = {f"object[{k}]": plain(obj[k]) for k in obj.keys()}
    for pb in obj.pose.bones:
        for k in pb.keys():
            out[f"{pb.name}[{k}]"] = plain(pb[k])
    return json.dumps(out, sort_keys=True, default=str)


def evaluated_clip(addon, obj, mapping, frames, fps: float, posed=None):
    """The motion Blender evaluates (constraints included) at scene `frames`, read back into
    an SMPL-space Clip through the native Retarget of `mapping` on `obj`: what renders,
    independent of the F-curves the add-on wrote. `posed`: another armature object with the
    same bones at the same rest whose evaluated pose is read instead (a generated Rigify
    rig read on its DEF- skeleton, `obj`). Returns (clip, RigIO)."""
    rio = addon.rig_io.RigIO(obj, mapping)
    posed = posed or obj
    scene = bpy.context.scene
    rest = rio.rest_orientations
    T, J = len(frames), len(rio.names)
    local = np.empty((T, J, 3, 3))
    positions = np.empty((T, 3))
    for t, f in enumerate(frames):
        scene.frame_set(int(f))
        ev = posed.evaluated_get(bpy.context.evaluated_depsgraph_get())
        world = np.array([np.array(ev.pose.bones[n].matrix)[:3, :3] for n in rio.names])
        u, _, vt = np.linalg.svd(world)  # pose matrices may carry scale: keep their rotation
        world = u @ vt
        for j, p in enumerate(rio.parents):
            if p < 0:
                local[t, j] = rest[j].T @ world[j]
            else:
                local[t, j] = (rest[p].T @ rest[j]).T @ world[p].T @ world[j]
        positions[t] = tuple(ev.pose.bones[rio.names[0]].head)
    return rio.retarget.to_smpl(fps, positions, local), rio


def smpl_local_angles(a, b, joints) -> dict:
    """Per SMPL joint name: geodesic angles (degrees, per frame) between the local rotations
    of two Clips."""
    import dancelm_native as dn

    names = list(dn.smpl_joint_names())
    ra, rb = np.asarray(a.rotations), np.asarray(b.rotations)
    out = {}
    for joint in joints:
        j = names.index(joint)
        ma = np.array([dn.axis_angle_to_matrix(v) for v in ra[:, j]])
        mb = np.array([dn.axis_angle_to_matrix(v) for v in rb[:, j]])
        out[joint] = angle_between(ma, mb)
    return out


def quantization_bound_deg(addon, model_path: str, joint: str) -> float:
    """Half a bin on each axis-angle channel of `joint`, as an angle (the tokenizer's error)."""
    tok = addon.models.load(model_path).tokenizer
    spec = json.loads(tok.spec_json())
    half = {c["name"]: (c["hi"] - c["lo"]) / spec["bins"] / 2 for c in spec["channels"]}
    return math.degrees(math.sqrt(sum(half[f"{joint}.{x}"] ** 2 for x in "xyz")))


def unkeyed_channels(addon, obj, action, bones, location_bones, frames) -> list:
    """'bone.attribute[i]' for each rotation channel of `bones` (in the bone's mode) and
    location channel of `location_bones` that lacks a key on some frame of `frames`."""
    fcurves = {(fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(action, obj)}
    missing = []
    want = set(int(f) for f in frames)
    for bone in bones:
        attr, count = addon.rig_io.rotation_path(obj.pose.bones[bone])
        channels = [(attr, i) for i in range(count)] + \
            ([("location", i) for i in range(3)] if bone in location_bones else [])
        for attr, i in channels:
            fc = fcurves.get((addon.rig_io.bone_path(bone, attr), i))
            keyed = set()
            if fc is not None:
                co = np.empty(2 * len(fc.keyframe_points))
                fc.keyframe_points.foreach_get("co", co)
                keyed = set(np.round(co[0::2]).astype(int).tolist())
            if not want <= keyed:
                missing.append(f"{bone}.{attr}[{i}]")
    return missing


# --- drawing panels into a recording layout, with the width each text gets ----------------
# Measured in Blender 3.4.1 in an Xvfb window at 72 dpi (UI scale 1), View3D sidebar at its
# default 220 px: the widest text (px, blf font 0 at 11 pt) each kind of item shows
# unclipped. A plain label 170 (in a sub-panel too), one in a box 158, one with an icon
# 142; a checkbox's text 146; a button's 165 (147 with an icon); a drop-down's 148; a
# search field's (bone or object: an icon and a clear button) 117; a label beside an icon
# button 145; a checkbox behind an unembossed disclosure triangle 130; of two buttons in a
# row, each gets half. They fit one model: the layout is 180 px wide, a box takes 12, and
# each item adds to its text the overhead below. A row shares its width as Blender's row
# layout does (ui_litem_layout_row): in proportion to each item's estimated width, which
# for an item with text is 10 UI units whatever the text (UI_UNIT_X * 10 in
# ui_text_icon_width), for an icon-only button 1.5, for an unembossed icon 1. Editable
# fields (search, text) are marked: their value may scroll.
SIDEBAR_WIDTH = 220
LAYOUT_WIDTH = 180
BOX_INSET = 12
OVERHEAD = {"label": 10, "checkbox": 34, "button": 15, "dropdown": 32, "number": 30, "text": 20, "search": 63}
ICON = {"label": 28, "checkbox": 0, "button": 18, "dropdown": 18, "number": 0, "text": 18, "search": 0}
FIELDS = ("search", "text")
UNIT = 20                  # UI_UNIT_X at UI scale 1
TEXT_ESTIMATE = 10 * UNIT  # what a row's layout reckons an item with text needs
ICON_ONLY = 1.5 * UNIT     # ... an icon-only button or label
ICON_ONLY_UNEMBOSSED = 1 * UNIT  # ... an icon-only toggle drawn without emboss (a disclosure triangle)
ROW_GAP = 4                # between the items of a row that is not aligned


def text_width(text: str) -> float:
    """Width of `text` in pixels in Blender's UI font at the default UI scale (11 pt)."""
    import blf

    try:
        blf.size(0, 11)
    except TypeError:  # Blender before 4.0 takes a dpi
        blf.size(0, 11, 72)
    return float(blf.dimensions(0, text)[0])


class _Item:
    """A drawn item: the width its text needs (`need`) and what a row reckons it needs
    (`estimate`); `fixed`: an icon-only item's estimate."""
    def __init__(self, kind, text, icon=False, fixed=None, where=""):
        self.kind, self.text, self.icon, self.fixed, self.where = kind, text, icon, fixed, where
        self.need = fixed if fixed is not None else text_width(text) + OVERHEAD[kind] + (ICON[kind] if icon else 0)
        self.estimate = fixed if fixed is not None else TEXT_ESTIMATE


class Recorder:
    """Stands in for a UILayout: records labels, props (with the text shown) and operator
    buttons, so a test can read what a panel draws, and lays them out with the model above
    so that fits() can tell which texts would be cut at the sidebar's default width."""
    def __init__(self, log, kind="column", factor=0.5, columns=1, inset=0):
        self.log = log
        self.kind, self.factor, self.columns, self.inset = kind, factor, columns, inset
        self.children = []
        self.enabled = True
        self.scale_y = 1.0
        self.scale_x = 1.0
        self.ui_units_x = 0
        self.alignment = "EXPAND"
        self.use_property_split = False
        self.use_property_decorate = False
        self.align = False

    def _add(self, child):
        self.children.append(child)
        return child

    def row(self, align=False, **k):
        r = self._add(Recorder(self.log, "row"))
        r.align = align
        return r

    def column(self, align=False, **k):
        return self._add(Recorder(self.log, "column"))

    def box(self):
        return self._add(Recorder(self.log, "column", inset=BOX_INSET))

    def split(self, factor=0.5, align=False):
        return self._add(Recorder(self.log, "split", factor=factor))

    def grid_flow(self, columns=0, **k):
        return self._add(Recorder(self.log, "grid", columns=max(1, columns)))

    column_flow = grid_flow

    def separator(self, **k):
        pass

    def label(self, text="", icon="NONE", **k):
        self.log["labels"].append(text)
        has_icon = icon not in ("NONE", "")
        self._add(_Item("label", text, has_icon, fixed=ICON_ONLY if not text and has_icon else None,
                        where=f"label '{text}'") if (text or has_icon) else _Item("label", "", fixed=0))

    def prop(self, data, name, text=None, icon="NONE", toggle=None, emboss=True, slider=False, expand=False, **k):
        self.log["props"].append(name)
        rna = data.bl_rna.properties[name]
        shown = rna.name if text is None else text
        has_icon = icon not in ("NONE", "")
        where = f"prop {name} '{shown}'"
        if rna.type == "BOOLEAN":
            if not shown:
                self._add(_Item("button", "", fixed=ICON_ONLY if emboss else ICON_ONLY_UNEMBOSSED, where=where))
            else:
                self._add(_Item("button" if toggle else "checkbox", shown, has_icon and bool(toggle), where=where))
        elif rna.type == "ENUM" and not expand:
            value = getattr(data, name)
            item = bpy.types.UILayout.enum_item_name(data, name, value) if value else ""  # dynamic items too
            target = self
            if shown:  # the name beside the drop-down
                target = self._add(Recorder(self.log, "row"))
                target.align = True
                target._add(_Item("label", shown, where=where + " (its name)"))
            target._add(_Item("dropdown", item, has_icon, where=where + f" = '{item}'"))
        elif rna.type in ("INT", "FLOAT"):
            value = getattr(data, name)
            value = str(value) if rna.type == "INT" else f"{value:.{max(0, rna.precision)}f}"
            self._add(_Item("number", (shown + " " + value) if shown else value, where=where))
        elif rna.type == "POINTER":
            value = getattr(data, name)
            self._add(_Item("search", getattr(value, "name", "") if value is not None else "", True, where=where))
        else:
            value = str(getattr(data, name))
            self._add(_Item("text", value or shown, has_icon, where=where))

    def prop_search(self, data, name, search_data, search_name, text=None, icon="NONE", **k):
        self.log["searches"].append([getattr(data, "joint", name), getattr(data, name)])
        self._add(_Item("search", str(getattr(data, name)), icon not in ("NONE", ""), where=f"search {name}"))

    def operator(self, idname, text=None, icon="NONE", **k):
        props = OperatorProps(idname)
        self.log["operators"].append(props)
        shown = props.label if text is None else text
        has_icon = icon not in ("NONE", "")
        self._add(_Item("button", shown, has_icon, fixed=ICON_ONLY if not shown else None,
                        where=f"operator {idname} '{shown}'"))
        return props

    if "progress" in bpy.types.UILayout.bl_rna.functions:  # Blender 4.0+
        def progress(self, factor=0.0, type="BAR", text=""):
            self.log["progress"].append({"factor": float(factor), "text": text})
            self._add(_Item("button", text, where=f"progress '{text}'"))

    # --- layout ---------------------------------------------------------------------------
    @property
    def estimate(self) -> float:
        estimates = [c.estimate for c in self.children]
        if not estimates:
            return 0.0
        return sum(estimates) if self.kind == "row" else max(estimates)

    def fits(self, width: float, out: list) -> list:
        """Appends {where, text, need, width} for every text item, as laid out in `width`."""
        width -= self.inset
        if self.kind == "row":
            items = [c for c in self.children if c.estimate > 0]
            rest = width - (0 if self.align else ROW_GAP * (len(items) - 1))
            total = sum(c.estimate for c in items)
            pairs = [(c, rest * c.estimate / total) for c in items]
        elif self.kind == "split":
            n = len(self.children)
            widths = [width * self.factor] + [width * (1 - self.factor) / max(1, n - 1)] * (n - 1)
            pairs = list(zip(self.children, widths))
        elif self.kind == "grid":
            pairs = [(c, width / self.columns) for c in self.children]
        else:
            pairs = [(c, width) for c in self.children]
        for child, w in pairs:
            if isinstance(child, _Item):
                if child.text:
                    out.append({"where": child.where, "text": child.text, "need": round(child.need, 1),
                                "width": round(w, 1), "cut": child.need > w + 1e-6,
                                "field": child.kind in FIELDS})
            else:
                child.fits(w, out)
        return out


class OperatorProps:
    """An operator button's properties, refusing names the operator does not have."""
    def __init__(self, idname):
        module, name = idname.split(".")
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        object.__setattr__(self, "idname", idname)
        object.__setattr__(self, "label", rna.name)
        object.__setattr__(self, "values", {})
        object.__setattr__(self, "_names", set(rna.properties.keys()))

    def __setattr__(self, name, value):
        if name not in self._names:
            raise AttributeError(f"{self.idname} has no property '{name}'")
        self.values[name] = value


def draw_panel(panel_class, context=None) -> dict:
    """What a panel's draw() puts on a recording layout; "texts" has every text with the
    width it needs and gets at the sidebar's default width ("cut": it would not fit)."""
    log = {"labels": [], "props": [], "searches": [], "operators": [], "progress": []}
    root = Recorder(log)
    panel_class.draw(type("PanelSelf", (), {"layout": root})(), context or bpy.context)
    log["texts"] = root.fits(LAYOUT_WIDTH, [])
    return log


def button(log, idname: str) -> dict:
    """The properties of the first button of operator `idname` a drawn panel has."""
    for op in log["operators"]:
        if op.idname == idname:
            return op.values
    raise KeyError(f"the panel has no {idname} button (it has {[o.idname for o in log['operators']]})")


PRIMARY_CHILD = {"pelvis": "spine1", "spine3": "neck"}


def smpl_world(clip) -> np.ndarray:
    """(T,24,3,3) world rotations of a Clip (SMPL forward kinematics)."""
    import dancelm_native as dn

    parents = list(dn.smpl_parents())
    rot = np.asarray(clip.rotations)
    local = np.array([[dn.axis_angle_to_matrix(v) for v in frame] for frame in rot])
    world = np.empty_like(local)
    for j, p in enumerate(parents):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return world


def smpl_ancestors(joint: str) -> list:
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    out, p = [], parents[names.index(joint)]
    while p >= 0:
        out.append(names[p])
        p = parents[p]
    return out


def primary_child(joint: str) -> str:
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    kids = [names[k] for k, p in enumerate(parents) if p == names.index(joint)]
    return PRIMARY_CHILD.get(joint, kids[0] if kids else "")


def kept_relative(clip, joint: str, kept, skip=()) -> tuple:
    """(T,3,3) rotation of SMPL `joint` relative to its nearest ancestor among `kept` and
    not in `skip` (the tokenizer's joints: a joint it drops folds into the joint below, so
    that is what a controlled joint holds), and (T,3) the direction of its bone in that
    frame."""
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    offsets = np.asarray(dn.smpl_offsets())
    world = smpl_world(clip)
    j = names.index(joint)
    a = parents[j]
    while a >= 0 and (names[a] not in kept or names[a] in skip):
        a = parents[a]
    rel = world[:, j] if a < 0 else np.einsum("tba,tbc->tac", world[:, a], world[:, j])
    kids = [k for k, p in enumerate(parents) if p == j]
    k = names.index(PRIMARY_CHILD[joint]) if joint in PRIMARY_CHILD else kids[0]
    d = rel @ offsets[k]
    return rel, d / np.linalg.norm(d, axis=1, keepdims=True)


def bone_direction_cosines(a, b, joints) -> dict:
    """Per SMPL joint: mean cosine between the world directions of its bone (towards its
    primary child) in two Clips."""
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    offsets = np.asarray(dn.smpl_offsets())
    wa, wb = smpl_world(a), smpl_world(b)
    out = {}
    for joint in joints:
        j = names.index(joint)
        kids = [k for k, p in enumerate(parents) if p == j]
        if not kids:
            continue
        k = names.index(PRIMARY_CHILD[joint]) if joint in PRIMARY_CHILD else kids[0]
        da, db = wa[:, j] @ offsets[k], wb[:, j] @ offsets[k]
        cos = np.sum(da * db, axis=1) / np.linalg.norm(da, axis=1) / np.linalg.norm(db, axis=1)
        out[joint] = float(cos.mean())
    return out
