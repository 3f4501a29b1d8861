"""One "Generate continuation" run, in three phases:

prepare (main thread): validates every input and reads the rig's keys into Clips; raises
    JobError naming the problem before anything in the scene is touched.
run (any thread, no bpy): the native sampler — the one place the add-on calls
    Model.generate.
apply (main thread): resamples the results onto scene frames and writes each variation
    as a new action (a copy of the source action, so frames before the continuation stay
    as they were); the source action is never modified. Only then, in the same undo step,
    does the armature get the rig settings its mapping needs (a generated Rigify rig's
    limbs to FK); a failure on the way puts everything back.
"""

from __future__ import annotations

import contextlib
import json
import os
import time

import bpy
import numpy as np

from . import mapping_store, models, music_io
from .action_compat import action_fcurves, assign_action, new_fcurve
from .core import contact, controls, job_checks, music, output_paths, variation_files
from .core.native_loader import native
from .core.params import Settings
from .core.timeline import make_timeline
from .rig_io import RigIO

# The conditioning groups in the tokenizer's prefix order (dancer, genre, music, source).
CONDITION_GROUPS = tuple(native().CONDITION_GROUPS)


class JobError(ValueError):
    pass


@contextlib.contextmanager
def checked():
    """A bad input's ValueError (core's checks, the model file's ModelError, the timeline,
    the mapping, the rig's RigError, the output paths) raised as a JobError with its
    message."""
    try:
        yield
    except JobError:
        raise
    except ValueError as e:
        raise JobError(str(e)) from None


def parse_joint_list(text: str) -> list:
    return [j.strip() for j in text.replace(";", ",").split(",") if j.strip()]


def leaf_joints(kept) -> list:
    """SMPL joints the tokenizer drops that have no kept joint below them (feet, head,
    wrists, hands by default): their values are kept from the rig when writing back."""
    dn = native()
    names, parents = dn.smpl_joint_names(), dn.smpl_parents()
    has_kept_below = set()
    for j in range(len(names)):
        if names[j] in kept:
            p = parents[j]
            while p >= 0:
                has_kept_below.add(p)
                p = parents[p]
    return [j for j in range(len(names)) if names[j] not in kept and j not in has_kept_below]


def write_contact_keys(obj, action, contacts, tl) -> None:
    """Keys the contact properties (core/contact.py) in `action` on the continuation's scene
    frames (constant interpolation: a foot is planted or not), from the model frames nearest
    each."""
    fcurves = action_fcurves(action, obj, ensure=True)
    frames = tl.output_frames()
    for foot, name in enumerate(contact.CONTACT_PROPERTIES):
        path = f'["{name}"]'
        old = fcurves.find(path, index=0)
        if old is not None:  # the source action was a generated one
            fcurves.remove(old)
        fc = new_fcurve(fcurves, path, 0, "DanceLM contact")
        co = np.empty(2 * len(frames))
        co[0::2] = frames
        co[1::2] = [float(contacts[tl.model_frame_at(f), foot]) for f in frames]
        fc.keyframe_points.add(len(frames))
        fc.keyframe_points.foreach_set("co", co)
        for point in fc.keyframe_points:
            point.interpolation = "CONSTANT"
        fc.update()


class GenerationJob:
    def __init__(
        self,
        scene,
        settings: Settings,
        preference_model: str = "",
        preference_threads: int = 0,
        music_settings: music.MusicSettings | None = None,
    ):
        """The prepare phase, step by step: every input checked (core/job_checks.py has the
        checks that need no Blender) and the rig's keys read, before anything in the scene
        is touched; each problem a JobError."""
        self.settings = s = settings
        self.music = music_settings or music.MusicSettings()
        self.scene = scene
        self.warnings: list = []
        self.results = None
        self.contacts = None
        self.contact_reports = None
        self.actions = []
        self.seconds = 0.0
        # The sampling settings are the native module's to check (run() reports its error).
        with checked():
            self.obj = self.find_armature(s.armature)
            self.load_model(s.model_path, preference_model)
            self.threads = s.threads if s.threads > 0 else max(0, preference_threads)
            tok = self.model.tokenizer
            self.conditions = job_checks.resolve_conditions(
                s.conditions, tok.conditions, os.path.basename(self.model_path)
            )
            self.timeline = self.make_timeline(scene, tok.fps)
            self.beats, self.sampler_beats = self.find_beats(scene)
            self.map_rig()
            self.controlled = job_checks.controlled_joints(
                s.controlled, tok.joints, self.mapping.bones, self.obj.name
            )
            self.source_action = self.find_source_action()
            if s.bvh_out:  # every variation's file, before the work
                output_paths.check_output_files(
                    [self.bvh_path(k) for k in range(s.variations)], "bvh_out"
                )
            self.read_keys()

    @staticmethod
    def find_armature(name: str):
        obj = bpy.data.objects.get(name) if name else None
        job_checks.check_armature(name, obj.type if obj is not None else None)
        return obj

    def load_model(self, path: str, preference_model: str) -> None:
        self.model_path = models.resolve_path(path, preference_model)
        self.model = models.load(self.model_path)  # a ModelError names the file

    def make_timeline(self, scene, model_fps: float):
        """The prompt's scene frames (the settings' or the scene's range) and the frames to
        generate, between the scene's and the model's frame rates."""
        s = self.settings
        scene_fps = scene.render.fps / scene.render.fps_base
        start = scene.frame_start if s.prompt_start is None else s.prompt_start
        end = scene.frame_end if s.prompt_end is None else s.prompt_end
        return make_timeline(start, end, s.frames, scene_fps, model_fps)

    def map_rig(self) -> None:
        """The armature's mapping onto SMPL and the reader/writer of its keys."""
        obj = self.obj
        self.mapping = mapping_store.mapping_for_object(obj, self.settings.rig_preset)
        job_checks.check_mapped(self.mapping.count, obj.name)
        self.rig = RigIO(obj, self.mapping)
        warning = job_checks.unmapped_joints_warning(
            self.model.tokenizer.joints, self.mapping.bones, obj.name
        )
        if warning:
            self.warnings.append(warning)

    def find_source_action(self):
        """The animator's action (never modified), with keys for every controlled joint."""
        ad = self.obj.animation_data
        action = ad.action if ad is not None else None
        if action is None:
            raise JobError(
                f"armature '{self.obj.name}' has no action: key the prompt (and any controlled "
                "joints) first"
            )
        self.warnings += job_checks.controlled_keys_warnings(
            self.controlled,
            self.mapping.bones,
            self.rig.keyed_bones(action),
            self.timeline.prompt_end + self.timeline.frames,
            action.name,
        )
        return action

    def read_keys(self) -> None:
        """The prompt and the controlled joints on the model's timeline, and the keys kept
        on the scene's frames (written back as keyed)."""
        tl = self.timeline
        control = self.rig.read_clip(self.source_action, tl.control_times(), tl.model_fps)
        self.keep = self.rig.read_clip(self.source_action, tl.output_frames(), tl.scene_fps)
        self.prompt = control.slice(0, tl.prompt_frames)
        self.control = control if self.controlled else None
        if self.control is not None:
            self.warnings += self.out_of_range_controls(control, tl.prompt_frames)

    def find_beats(self, scene):
        """The beats of the Music box's source on scene frames (core.music.Beats, or None),
        and the same on the sampler's timeline (core.music.SamplerBeats)."""
        m = self.music
        try:
            beats = music_io.beats_of_scene(scene, m.source, m.bpm, m.first_beat, m.beats_file)
        except ValueError as e:
            raise JobError(f"music: {e}") from None
        tl = self.timeline
        placed = music.sampler_beats(beats, tl.prompt_times()[0], tl.scene_fps, tl.model_fps)
        if beats is not None and beats.message:
            self.warnings.append(f"music: {beats.message}")
        return beats, placed

    def out_of_range_controls(self, control, prompt_frames: int) -> list:
        """A warning for each controlled joint whose keys over the generated range (control
        frames from `prompt_frames` on) leave the model's fitted range (the tokenizer spec's
        per-channel lo..hi): the joint and the fraction of frames the model sees clamped.
        The keys themselves come back as keyed (controls.keep_as_keyed)."""
        tok = self.model.tokenizer
        spec = json.loads(tok.spec_json())
        # Over the whole control clip, so the first generated frame's root steps start from
        # the prompt's last frame.
        values = np.asarray(tok.channel_values(control))[prompt_frames:]
        found = controls.clamped_fractions(values, spec["channels"], self.controlled)
        name = os.path.basename(self.model_path)
        return [
            controls.clamp_warning(joint, found[joint], name)
            for joint in self.controlled
            if joint in found
        ]

    # --- the native sampler ------------------------------------------------------------
    def run(self, progress=None, cancel=None) -> None:
        s = self.settings
        beats = self.sampler_beats.kwargs()
        # A model with contact channels says, per frame, which feet are planted: the tokens
        # carry them (the animator's contact properties) and the contact step reports what
        # it did (its IK residuals).
        has_contact = bool(getattr(self.model.tokenizer, "contact_channels", False))
        t0 = time.perf_counter()
        out = self.model.generate(
            frames=self.timeline.model_frames,
            conditions=self.conditions,
            prompt=self.prompt,
            control=self.control,
            control_joints=self.controlled,
            seed=s.seed,
            variations=s.variations,
            temperature=s.temperature,
            top_k=s.top_k,
            top_p=s.top_p,
            guidance=s.guidance,
            # On is the sampler's default: it acts where the model has contact channels.
            feet_on_floor=None if s.feet_on_floor else False,
            progress=progress,
            cancel=cancel,
            threads=self.threads,
            return_tokens=has_contact,
            return_contact=has_contact,
            **beats,
        )
        self.seconds = time.perf_counter() - t0
        self.contacts = None  # per variation: model frames x 2 (left, right), 0/1
        self.contact_reports = None
        if has_contact:
            out, tokens, self.contact_reports = out
            tok = self.model.tokenizer
            self.contacts = [np.asarray(tok.decode_contacts(t)).reshape(-1, 2) for t in tokens]
        self.results = out

    def leg_ik_note(self) -> str:
        return contact.leg_ik_note(getattr(self.mapping, "settings", None))

    def contact_summary(self) -> str:
        return contact.contact_summary(self.contact_reports) if self.contacts else ""

    # --- writing back ------------------------------------------------------------------
    def scene_clip(self, generated):
        """A generated Clip (model fps) on the scene frames of the continuation, with the
        dropped leaf joints (feet, head, hands) kept from the rig's own keys."""
        dn = native()
        tl = self.timeline
        joined = dn.concatenate(
            [self.prompt.slice(tl.prompt_frames - 1, tl.prompt_frames), generated]
        )
        joined = dn.Clip(tl.model_fps, joined.trans, joined.rotations).resample(tl.scene_fps)
        if joined.frames < tl.frames + 1:
            raise RuntimeError(f"resampling gave {joined.frames} frames, expected {tl.frames + 1}")
        out = joined.slice(1, tl.frames + 1)
        rotations = np.array(out.rotations)
        kept = set(self.model.tokenizer.joints)
        leaves = leaf_joints(kept)
        rotations[:, leaves] = np.asarray(self.keep.rotations)[:, leaves]
        rotations, trans = controls.keep_as_keyed(
            rotations,
            out.trans,
            self.keep.rotations,
            self.keep.trans,
            self.controlled,
            kept,
            list(dn.smpl_joint_names()),
            list(dn.smpl_parents()),
        )
        return dn.Clip(tl.scene_fps, trans, rotations)

    def bones_kept_as_keyed(self) -> list:
        """Bones whose rotation keys are copied from the source action (the controlled
        joints' bones and chains, and those of the dropped joints folded into them)."""
        dn = native()
        joints = controls.joints_kept_as_keyed(
            self.controlled,
            set(self.model.tokenizer.joints),
            list(dn.smpl_joint_names()),
            list(dn.smpl_parents()),
        )
        bones = []
        for joint in joints:
            if joint in self.mapping.bones:
                bones.append(self.mapping.bones[joint])
                bones.extend(getattr(self.mapping, "chains", {}).get(joint, []))
        return bones

    def action_name(self, variation: int) -> str:
        return f"{self.source_action.name}.dancelm.s{self.settings.seed}.v{variation + 1}"

    def apply(self) -> list:
        """Writes every variation; returns the new actions (the first one is assigned).

        All or nothing: the rig settings the mapping needs (a generated Rigify rig's limbs
        to FK) are set only once every action is written, in the same undo step; if any
        step fails, the new actions are removed, the settings and the assigned action put
        back, and the error raised again, so a failed run leaves the scene as it was."""
        steps = self.apply_steps()
        for _ in steps:
            pass
        return self.actions

    def apply_steps(self):
        """apply() in steps, a generator: it yields (what, done, total) after each variation's
        BVH and each variation's keys, so that the operator writes a long, wide result on
        its timer's ticks and the UI stays responsive. Closing it before the end (a cancel
        while writing) undoes what it wrote, as a failure does; at the end self.actions
        holds the new actions."""
        if self.results is None:
            raise RuntimeError("apply() before run()")
        dn = native()
        tl = self.timeline
        n = len(self.results)
        clips = []
        for k, g in enumerate(self.results):
            clips.append(self.scene_clip(g))  # may raise: still nothing changed
            if self.settings.bvh_out:  # before the scene changes: a failed write changes nothing
                dn.write_bvh(clips[-1], self.bvh_path(k))
            yield ("preparing", k + 1, n)
        actions = []
        settings_before = mapping_store.rig_settings_snapshot(self.obj, self.mapping)
        try:
            for k, clip in enumerate(clips):
                action = self.source_action.copy()
                actions.append(action)
                action.name = self.action_name(k)
                action.use_fake_user = True
                self.rig.write_clip(
                    action,
                    clip,
                    tl.output_frames(),
                    tl.prompt_end,
                    keyed_from=self.source_action,
                    keyed_bones=self.bones_kept_as_keyed(),
                    keyed_location=controls.ROOT in self.controlled,
                )
                # An ID property keeps the source action alive (it loses its user below) without
                # touching the source action itself.
                action["dancelm_source_action"] = self.source_action
                action["dancelm"] = {
                    "seed": self.settings.seed,
                    "variation": k + 1,
                    "seconds": round(self.seconds, 3),
                    "model": os.path.basename(self.model_path),
                    "prompt": [tl.prompt_start, tl.prompt_end],
                    "generated": [tl.prompt_end + 1, tl.prompt_end + tl.frames],
                    "controlled": ",".join(self.controlled),
                    "rig": self.mapping.summary(),
                    "beats": self.beats.summary() if self.beats is not None else "none",
                    **{g: v for g, v in self.conditions.items()},
                }
                if self.contacts is not None:
                    write_contact_keys(self.obj, action, self.contacts[k], tl)
                clips[k] = None  # its keys are in the action now
                if k + 1 < n:
                    yield ("writing keys", k + 1, n)
            self.warnings += mapping_store.apply_rig_settings(
                self.obj, self.mapping
            )  # e.g. Rigify limbs to FK
            if self.contacts is not None:
                for name in contact.CONTACT_PROPERTIES:  # what the keyed curves animate
                    if name not in self.obj.keys():
                        self.obj[name] = 0
            assign_action(self.obj, actions[0])
        except BaseException:  # GeneratorExit (closed early) included
            self._undo_apply(actions, settings_before)
            raise
        self.actions = actions

    def _undo_apply(self, actions, settings_before) -> None:
        """Puts back what a failed apply() changed: the armature's action and rig settings,
        and removes the actions it made."""
        try:
            ad = self.obj.animation_data
            if ad is not None and ad.action != self.source_action:
                assign_action(self.obj, self.source_action)
            mapping_store.restore_rig_settings(self.obj, settings_before)
        except ReferenceError:  # the armature was deleted meanwhile: nothing of it to restore
            pass
        for action in actions:
            try:
                bpy.data.actions.remove(action)
            except ReferenceError:
                pass

    def bvh_path(self, variation: int) -> str:
        first = os.path.abspath(bpy.path.abspath(self.settings.bvh_out))
        return variation_files.variation_path(first, variation)
