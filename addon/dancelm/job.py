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

import json
import os
import time

import bpy
import numpy as np

from . import mapping_store, models, music_io
from .action_compat import action_fcurves, assign_action, new_fcurve
from .core import condition_words, contact, controls, mapping, music, output_paths, variation_files
from .core.native_loader import native
from .core.params import Settings
from .core.timeline import make_timeline
from .rig_io import RigError, RigIO

# The conditioning groups in the tokenizer's prefix order (dancer, genre, music, source).
CONDITION_GROUPS = tuple(native().CONDITION_GROUPS)


class JobError(ValueError):
    pass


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
        self.settings = s = settings
        self.music = music_settings or music.MusicSettings()
        self.scene = scene
        self.warnings: list = []
        self.results = None
        self.contacts = None
        self.contact_reports = None
        self.actions = []
        self.seconds = 0.0

        obj = bpy.data.objects.get(s.armature) if s.armature else None
        if not s.armature:
            raise JobError("no armature given (set 'armature' to an armature object's name)")
        if obj is None:
            raise JobError(f"no object named '{s.armature}'")
        if obj.type != "ARMATURE":
            raise JobError(f"object '{s.armature}' is a {obj.type.lower()}, not an armature")
        self.obj = obj
        # The sampling settings are the native module's to check (run() reports its error).

        self.model_path = models.resolve_path(s.model_path, preference_model)
        try:
            self.model = models.load(self.model_path)
        except models.ModelError as e:
            raise JobError(str(e)) from None
        tok = self.model.tokenizer
        self.threads = s.threads if s.threads > 0 else max(0, preference_threads)

        vocab = tok.conditions
        self.conditions = {}
        for group, value in s.conditions.items():
            if group not in vocab and not value:  # a group this model lacks, not asked for
                continue
            if group not in vocab:
                raise JobError(
                    f"unknown conditioning group '{group}' (the model has {', '.join(vocab)})"
                )
            # An alias or another case (AIST++'s gKR for krump) stands for its value.
            value = condition_words.resolve(group, value or "none", vocab[group])
            if value not in vocab[group]:
                raise JobError(
                    f"unknown {group} '{value}' for model {os.path.basename(self.model_path)} "
                    f"(known: {', '.join(vocab[group])})"
                )
            self.conditions[group] = value

        scene_fps = scene.render.fps / scene.render.fps_base
        start = scene.frame_start if s.prompt_start is None else s.prompt_start
        end = scene.frame_end if s.prompt_end is None else s.prompt_end
        try:
            self.timeline = make_timeline(start, end, s.frames, scene_fps, tok.fps)
        except ValueError as e:
            raise JobError(str(e)) from None

        self.beats, self.sampler_beats = self.find_beats(scene)

        try:
            self.mapping = mapping_store.mapping_for_object(obj, s.rig_preset)
        except ValueError as e:
            raise JobError(str(e)) from None
        if self.mapping.count == 0:
            example = ", ".join(f"'{j}'" for j in mapping.SMPL_JOINTS[:3])
            raise JobError(
                f"armature '{obj.name}' has no bones that a rig preset maps to SMPL "
                f"(presets: {', '.join(mapping.PRESETS)}; expected bones such as "
                f"{example})"
            )
        try:
            self.rig = RigIO(obj, self.mapping)
        except (RigError, ValueError) as e:
            raise JobError(str(e)) from None
        missing_kept = [j for j in tok.joints if j not in self.mapping.bones]
        if missing_kept:
            self.warnings.append(
                f"armature '{obj.name}' lacks bones for {', '.join(missing_kept)}; "
                "they are generated but not written"
            )

        controllable = ["root"] + list(tok.joints)
        self.controlled = []
        for joint in s.controlled:
            if joint not in controllable:
                raise JobError(
                    f"controlled joint '{joint}' is not one the model generates "
                    f"(controllable: {', '.join(controllable)})"
                )
            if joint != "root" and joint not in self.mapping.bones:
                raise JobError(f"controlled joint '{joint}' has no bone on armature '{obj.name}'")
            if joint not in self.controlled:
                self.controlled.append(joint)

        ad = obj.animation_data
        self.source_action = ad.action if ad is not None else None
        if self.source_action is None:
            raise JobError(
                f"armature '{obj.name}' has no action: key the prompt (and any controlled "
                "joints) first"
            )
        keyed = self.rig.keyed_bones(self.source_action)
        last_frame = self.timeline.prompt_end + self.timeline.frames
        for joint in self.controlled:
            bone = self.mapping.bones["pelvis" if joint == "root" else joint]
            if joint == "root":
                continue
            if bone not in keyed:
                raise JobError(
                    f"controlled joint '{joint}': bone '{bone}' has no rotation keys in "
                    f"action '{self.source_action.name}'"
                )
            if keyed[bone] < last_frame:
                self.warnings.append(
                    f"controlled joint '{joint}': keys end at frame {keyed[bone]:g}, "
                    f"it holds that pose up to frame {last_frame}"
                )

        if s.bvh_out:  # every variation's file, before the work
            try:
                output_paths.check_output_files(
                    [self.bvh_path(k) for k in range(s.variations)], "bvh_out"
                )
            except ValueError as e:
                raise JobError(str(e)) from None

        tl = self.timeline
        try:
            control = self.rig.read_clip(self.source_action, tl.control_times(), tl.model_fps)
            self.keep = self.rig.read_clip(self.source_action, tl.output_frames(), tl.scene_fps)
        except (RigError, ValueError) as e:
            raise JobError(str(e)) from None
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
