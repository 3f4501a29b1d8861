"""Moving motion between an armature's F-curves and SMPL-space Clips.

RigIO gathers an armature's rest pose (bone rest matrices in armature space) into the
native Retarget, reads the keyed motion at any (fractional) frames by evaluating the
action's F-curves in each bone's rotation mode, and writes motion back as keys with
keyframe_points.add + foreach_set. The armature object's rotation and scale are part of the
axis conversion, so a rotated or scaled armature object moves SMPL the right way up.

Root translation goes onto the top bone of the pelvis's hierarchy, or onto the mapping's
root_motion bone when the top one is not for animators (a generated Rigify rig's top bone
is the hidden MCH-torso.parent; the keys go on its torso control). That bone's ancestors
take no rotation keys, so they stay at rest and its location moves the rig as the top
bone's would.
"""

from __future__ import annotations

import collections

import bpy
import numpy as np
from mathutils import Euler, Matrix

from . import mapping_store
from .action_compat import action_fcurves, new_fcurve
from .core import rotations
from .core.native_loader import native


class RigError(ValueError):
    """Bad input on the rig's side (missing bones, NaN keys); nothing has been changed."""


def rotation_path(pose_bone):
    """(data path attribute, channel count) of a pose bone's rotation in its mode."""
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        return "rotation_quaternion", 4
    if mode == "AXIS_ANGLE":
        return "rotation_axis_angle", 4
    return "rotation_euler", 3


def bone_path(bone_name: str, attribute: str) -> str:
    return f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"].{attribute}'


def matrix_to_euler(m: np.ndarray, order: str, previous=None) -> np.ndarray:
    """(N,3,3) -> (N,3) Euler angles in Blender's `order`, each frame compatible with the one
    before it (the first with `previous`, if given), as Blender keeps Euler curves smooth."""
    out = np.empty(m.shape[:-2] + (3,))
    compat = None if previous is None else Euler(tuple(previous), order)
    for n in range(m.shape[0]):
        mat = Matrix(m[n].tolist())
        e = mat.to_euler(order, compat) if compat is not None else mat.to_euler(order)
        out[n] = tuple(e)
        compat = e
    return out


def _local_matrices(pose_bone, values: np.ndarray) -> np.ndarray:
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        return rotations.quat_to_matrix(values)
    if mode == "AXIS_ANGLE":
        return rotations.axis_angle_to_matrix(values)
    return rotations.euler_to_matrix(values, mode)


class RigIO:
    def __init__(self, obj, mapping):
        if obj is None or obj.type != "ARMATURE":
            raise RigError("no armature")
        self.obj = obj
        self.mapping = mapping
        bones = obj.data.bones
        pelvis = mapping.bones.get("pelvis")
        if pelvis is None or pelvis not in bones:
            raise RigError(
                f"armature '{obj.name}' has no bone for SMPL's pelvis (rig preset "
                f"{mapping.preset or 'none'})"
            )
        # The rig is the tree holding the pelvis bone, parents before children.
        top = bones[pelvis]
        while top.parent is not None:
            top = top.parent
        order = []
        stack = [top]
        while stack:
            b = stack.pop()
            order.append(b)
            stack.extend(reversed(list(b.children)))
        self.names = [b.name for b in order]
        index = {n: i for i, n in enumerate(self.names)}
        for joint, bone in mapping.bones.items():
            if bone not in index:
                raise RigError(
                    f"armature '{obj.name}': bone '{bone}' (SMPL {joint}) is not in the "
                    f"hierarchy under '{top.name}'"
                )
        self.parents = [index[b.parent.name] if b.parent is not None else -1 for b in order]
        self.rest_positions = np.array([tuple(b.head_local) for b in order], dtype=np.float64)
        rest = np.array(
            [[tuple(r) for r in b.matrix_local.to_3x3()] for b in order], dtype=np.float64
        )
        # Bone rest matrices are rotations up to rounding; orthonormalise so the native check holds.
        u, _, vt = np.linalg.svd(rest)
        self.rest_orientations = u @ vt
        world = np.array([tuple(r) for r in obj.matrix_world.to_3x3()], dtype=np.float64)
        scale = np.linalg.norm(world, axis=0)
        if not np.all(scale > 1e-9):
            raise RigError(f"armature '{obj.name}' has a zero scale")
        self.unit_scale = float(np.mean(scale))
        u, _, vt = np.linalg.svd(world / scale)
        object_rotation = u @ vt
        if np.linalg.det(object_rotation) < 0:
            raise RigError(f"armature '{obj.name}' is mirrored (negative scale)")
        dn = native()
        self.axis_conversion = np.asarray(dn.blender_to_smpl_axes()) @ object_rotation
        self.retarget = dn.Retarget(
            self.names,
            self.parents,
            self.rest_positions,
            self.rest_orientations,
            mapping.rig_joints(),
            self.axis_conversion,
            self.unit_scale,
            f"armature '{obj.name}'",
            **mapping_store.retarget_options(mapping, self.names, obj),
        )
        self.pose_bones = [obj.pose.bones[n] for n in self.names]
        # Bones that receive rotation keys: the mapped ones and their chains (mapping_store).
        self.mapped = sorted(index[b] for b in mapping_store.keyed_bones(mapping))
        self.motion = self._root_motion_index(getattr(mapping, "root_motion", "") or "", index)

    def _root_motion_index(self, bone: str, index: dict) -> int:
        """Index of the bone keyed with the root translation (see the module notes)."""
        if not bone:
            return 0
        if bone not in index:
            raise RigError(
                f"armature '{self.obj.name}': root motion bone '{bone}' is not in the hierarchy "
                f"under '{self.names[0]}'"
            )
        keyed = set(self.mapped)
        j = self.parents[index[bone]]
        while j >= 0:
            if j in keyed:
                raise RigError(
                    f"armature '{self.obj.name}': root motion bone '{bone}' hangs from "
                    f"'{self.names[j]}', which takes rotation keys "
                    "(its translation would turn with it)"
                )
            j = self.parents[j]
        return index[bone]

    @property
    def root_motion_bone(self) -> str:
        return self.names[self.motion]

    # --- reading -----------------------------------------------------------------------
    def _fcurve_lookup(self, action):
        fcurves = action_fcurves(action, self.obj) if action is not None else None
        return {} if fcurves is None else {(fc.data_path, fc.array_index): fc for fc in fcurves}

    def _evaluate(self, lookup, pose_bone, attribute, count, frames, static):
        path = bone_path(pose_bone.name, attribute)
        out = np.empty((len(frames), count))
        for i in range(count):
            fc = lookup.get((path, i))
            if fc is None:
                out[:, i] = static[i]
            else:
                out[:, i] = [fc.evaluate(f) for f in frames]
        bad = ~np.isfinite(out)
        if bad.any():
            t, i = np.argwhere(bad)[0]
            raise RigError(
                f"armature '{self.obj.name}': bone '{pose_bone.name}' {attribute}[{i}] is "
                f"not a number at frame {frames[t]:g}"
            )
        return out

    def keyed_bones(self, action) -> dict:
        """Bone name -> frame of its last rotation key, for bones with rotation keys."""
        lookup = self._fcurve_lookup(action)
        keyed = {}
        for pb in self.pose_bones:
            attribute, count = rotation_path(pb)
            path = bone_path(pb.name, attribute)
            for i in range(count):
                fc = lookup.get((path, i))
                if fc is not None and len(fc.keyframe_points) > 0:
                    keyed[pb.name] = max(keyed.get(pb.name, -np.inf), fc.keyframe_points[-1].co[0])
        return keyed

    def keyed_locations(self, action) -> dict:
        """Bone name -> frame of its last location key, for the bones the root translation
        is read from (the top bone and the root motion bone) that have location keys."""
        lookup = self._fcurve_lookup(action)
        keyed = {}
        for pb in {self.pose_bones[0], self.pose_bones[self.motion]}:
            for i in range(3):
                fc = lookup.get((bone_path(pb.name, "location"), i))
                if fc is not None and len(fc.keyframe_points) > 0:
                    keyed[pb.name] = max(keyed.get(pb.name, -np.inf), fc.keyframe_points[-1].co[0])
        return keyed

    @property
    def root_bones(self) -> list:
        """The bones whose location is the root translation: the top bone, and the root
        motion bone when that is another."""
        return [self.names[0]] + ([self.names[self.motion]] if self.motion != 0 else [])

    def read_motion(self, action, frames):
        """(root positions (T,3), local rotations (T,J,3,3)) at the given scene frames,
        evaluated through `action`; channels without F-curves keep the pose's value."""
        frames = [float(f) for f in frames]
        lookup = self._fcurve_lookup(action)
        T, J = len(frames), len(self.names)
        local = np.empty((T, J, 3, 3))
        for j, pb in enumerate(self.pose_bones):
            attribute, count = rotation_path(pb)
            values = self._evaluate(
                lookup, pb, attribute, count, frames, tuple(getattr(pb, attribute))
            )
            local[:, j] = _local_matrices(pb, values)
        root = self.pose_bones[0]
        loc = self._evaluate(lookup, root, "location", 3, frames, tuple(root.location))
        positions = self.rest_positions[0] + loc @ self.rest_orientations[0].T
        if self.motion != 0:  # its ancestors are at rest: its location adds in its rest axes
            pb = self.pose_bones[self.motion]
            loc = self._evaluate(lookup, pb, "location", 3, frames, tuple(pb.location))
            positions = positions + loc @ self.rest_orientations[self.motion].T
        return positions, local

    def read_clip(self, action, frames, fps: float):
        """A native Clip (SMPL space) of the keyed motion at `frames`, labelled `fps`."""
        positions, local = self.read_motion(action, frames)
        return self.retarget.to_smpl(fps, positions, local)

    # --- writing -----------------------------------------------------------------------
    def write_clip(self, action, clip, frames, after_frame: int, **keyed) -> int:
        """write_clip_steps in one go; returns the number of keys written."""
        counts = self.write_clip_steps(action, clip, frames, after_frame, **keyed)
        return collections.deque(counts, maxlen=1)[0]  # the last count: all keys written

    def write_clip_steps(
        self,
        action,
        clip,
        frames,
        after_frame: int,
        keyed_from=None,
        keyed_bones=(),
        keyed_location: bool = False,
    ):
        """Writes a Clip (one frame per entry of the integer scene `frames`) onto `action`:
        rotation keys on every mapped bone in its own rotation mode, location keys on the
        root motion bone (see the module notes). Keys already on those channels within the
        written frames are replaced;
        continuity (quaternion hemisphere, compatible Euler) starts from the action's value
        at `after_frame`, and every whole frame up to `after_frame` keeps its value
        (see _write_channels).

        `keyed_bones` (with `keyed_from`, the animator's action): bones whose rotation keys
        are the values `keyed_from` evaluates to at `frames`, channel by channel, instead of
        the clip's; with `keyed_location`, the root translation too (controlled joints come
        back exactly as keyed).

        A generator: it yields the keys written so far after each bone, so that a long clip
        can be written over several of the operator's timer ticks."""
        positions, local = self.retarget.from_smpl(clip)
        frames = np.asarray(frames, dtype=np.float64)
        if positions.shape[0] != len(frames):
            raise ValueError(
                f"write_clip: {positions.shape[0]} clip frames for {len(frames)} scene frames"
            )
        source = self._fcurve_lookup(keyed_from) if keyed_from is not None else None
        keyed_bones = set(keyed_bones) if source is not None else set()
        fcurves = action_fcurves(action, self.obj, ensure=True)
        lookup = {(fc.data_path, fc.array_index): fc for fc in fcurves}
        written = 0
        for j in self.mapped:
            pb = self.pose_bones[j]
            attribute, count = rotation_path(pb)
            if pb.name in keyed_bones:
                values = self._evaluate(
                    source, pb, attribute, count, frames, tuple(getattr(pb, attribute))
                )
                written += self._write_channels(
                    fcurves, lookup, pb, attribute, frames, values, after_frame
                )
                yield written
                continue
            previous = self._value_at(lookup, pb, attribute, count, after_frame)
            mode = pb.rotation_mode
            if mode == "QUATERNION":
                values = rotations.continuous_quats(rotations.matrix_to_quat(local[:, j]), previous)
            elif mode == "AXIS_ANGLE":
                prev_q = rotations.matrix_to_quat(rotations.axis_angle_to_matrix(previous[None]))[0]
                q = rotations.continuous_quats(rotations.matrix_to_quat(local[:, j]), prev_q)
                values = rotations.quat_to_axis_angle(q)
            else:
                values = matrix_to_euler(local[:, j], mode, previous)
            written += self._write_channels(
                fcurves, lookup, pb, attribute, frames, values, after_frame
            )
            yield written
        delta = positions - self.rest_positions[0]
        mover = self.pose_bones[self.motion]
        as_keyed = source is not None and keyed_location
        location = (
            self._evaluate(source, mover, "location", 3, frames, tuple(mover.location))
            if as_keyed
            else delta @ self.rest_orientations[self.motion]
        )
        written += self._write_channels(
            fcurves, lookup, mover, "location", frames, location, after_frame
        )
        top = self.pose_bones[0]
        if self.motion != 0 and any(
            (bone_path(top.name, "location"), i) in lookup for i in range(3)
        ):
            # The top bone's own location keys (read into the prompt) would add to the result.
            location = (
                self._evaluate(source, top, "location", 3, frames, tuple(top.location))
                if as_keyed
                else np.zeros_like(delta)
            )
            written += self._write_channels(
                fcurves, lookup, top, "location", frames, location, after_frame
            )
        yield written

    def _value_at(self, lookup, pb, attribute, count, frame):
        static = tuple(getattr(pb, attribute))
        return np.array(
            [
                lookup[(bone_path(pb.name, attribute), i)].evaluate(frame)
                if (bone_path(pb.name, attribute), i) in lookup
                else static[i]
                for i in range(count)
            ]
        )

    def _write_channels(self, fcurves, lookup, pb, attribute, frames, values, after_frame) -> int:
        """Keys `values` (T, channels) at `frames` on one property of a pose bone.

        The frames up to `after_frame` must evaluate as before, although the curve now gets
        new neighbours: the last old key at or before `after_frame` keeps its handles (its
        auto handles would otherwise be recomputed and bend the segment before it), and the
        whole frames between it and `after_frame` get keys holding the values they had
        (a channel with no key there gets one at `after_frame` holding its old value)."""
        path = bone_path(pb.name, attribute)
        static = tuple(getattr(pb, attribute))
        lo, hi = frames[0] - 0.5, frames[-1] + 0.5
        for i in range(values.shape[1]):
            fc = lookup.get((path, i))
            frozen = None
            if fc is None:
                fill = np.array([float(after_frame)])
                fill_values = np.array([static[i]])
                fc = new_fcurve(fcurves, path, i, pb.name)
                lookup[(path, i)] = fc
            else:
                points = fc.keyframe_points
                co = np.empty(2 * len(points))
                points.foreach_get("co", co)
                key_frames = co[0::2]
                before = np.nonzero(key_frames <= after_frame + 1e-6)[0]
                if len(before):
                    last = int(before[np.argmax(key_frames[before])])
                    fill = np.arange(
                        np.floor(key_frames[last] + 1e-6) + 1, after_frame + 1, dtype=np.float64
                    )
                    kp = points[last]
                    frozen = (
                        float(key_frames[last]),
                        tuple(kp.handle_left),
                        tuple(kp.handle_right),
                    )
                    kp.handle_left_type = "FREE"
                    kp.handle_right_type = "FREE"
                else:
                    fill = np.array([float(after_frame)])
                fill_values = np.array([fc.evaluate(f) for f in fill])
                doomed = np.nonzero((key_frames > lo) & (key_frames < hi))[0]
                for k in doomed[::-1]:
                    points.remove(points[int(k)], fast=True)
            points = fc.keyframe_points
            new_frames = np.concatenate([fill, frames])
            new_values = np.concatenate([fill_values, values[:, i]])
            start = len(points)
            points.add(len(new_frames))
            co = np.empty(2 * len(points))
            points.foreach_get("co", co)
            co[2 * start :: 2] = new_frames
            co[2 * start + 1 :: 2] = new_values
            points.foreach_set("co", co)
            fc.update()
            if frozen is not None:
                for kp in points:
                    if abs(kp.co[0] - frozen[0]) < 1e-6:
                        kp.handle_left, kp.handle_right = frozen[1], frozen[2]
                        break
        return values.shape[1] * len(frames)
