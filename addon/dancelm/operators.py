"""The operator dancelm.generate_continuation: a thin layer over job.GenerationJob, in its
three stages: prepare (validate and read the keys), run (sample), finish (write the actions).

Every setting is an operator property so scripts and tests can call it directly. Called
from a script (execute) or in background mode it runs synchronously; invoked from the UI it
samples in a background thread, with a progress bar in the panel and the status bar (frames
done, time left), and ESC or the Cancel button cancels. Every successful run becomes the
panel's list of variations (variations.record).

The panel's button is dancelm.generate_from_panel: the same properties and stages, and then
(shows_result) the playback range reaches the end of the continuation and the current frame
jumps to its first frame (scene_range), in the same undo step; in background mode it runs
synchronously too, so the click can be tested headless.
"""

from __future__ import annotations

import threading
import time

import bpy

from . import music_panel, param_props, preferences, progress, scene_range, variations
from .core import params
from .core.native_loader import NativeModuleMissing, native
from .job import CONDITION_GROUPS, GenerationJob, JobError, Settings, parse_joint_list

# What the panel shows while a run is in progress (progress.state).
status = progress.state


class _Generate:
    """The properties and stages both operators share (see the module notes)."""

    shows_result = False  # the panel's button: the timeline on the continuation

    armature: bpy.props.StringProperty(name="Armature", description="Name of the armature object")
    prompt_start: bpy.props.IntProperty(
        name="Prompt start",
        default=1,
        description="First prompt frame (default: the scene's start)",
    )
    prompt_end: bpy.props.IntProperty(
        name="Prompt end",
        default=250,
        description="Last prompt frame (default: the scene's end); "
        "the continuation starts on the frame after it",
    )
    controlled: bpy.props.StringProperty(
        name="Controlled joints",
        default="",
        description="Comma-separated SMPL joints (or 'root') whose keys over the generated range "
        "drive the generation; the others are generated",
    )
    model_path: bpy.props.StringProperty(
        name="Model",
        default="",
        subtype="FILE_PATH",
        description="Model file; empty: the preference, else the bundled model",
    )
    threads: bpy.props.IntProperty(
        name="Threads", default=0, min=0, description="0: the preference"
    )
    bvh_out: bpy.props.StringProperty(
        name="BVH output",
        default="",
        subtype="FILE_PATH",
        description="Also write the generated motion (SMPL space) as BVH",
    )
    rig_preset: bpy.props.StringProperty(
        name="Rig preset", default="", description="Rig mapping preset; empty: auto-detect"
    )

    def settings(self) -> Settings:
        props = self.properties
        return Settings(
            armature=self.armature,
            prompt_start=self.prompt_start if props.is_property_set("prompt_start") else None,
            prompt_end=self.prompt_end if props.is_property_set("prompt_end") else None,
            controlled=parse_joint_list(self.controlled),
            conditions={g: getattr(self, g) for g in CONDITION_GROUPS},
            **{p.name: getattr(self, p.name) for p in params.PARAMS if p.name != "guidance"},
            # Guidance not given: the scale the model file recommends (its sampling_defaults).
            guidance=self.guidance if props.is_property_set("guidance") else None,
            model_path=self.model_path,
            threads=self.threads,
            bvh_out=self.bvh_out,
            rig_preset=self.rig_preset,
        )

    def prepare(self, context):
        prefs = preferences.get(context)
        try:
            native()
            job = GenerationJob(
                context.scene,
                self.settings(),
                prefs.model_path if prefs else "",
                prefs.threads if prefs else 0,
                music_settings=music_panel.settings_of(self),
            )
        except (JobError, NativeModuleMissing) as e:
            self.report({"ERROR"}, str(e))
            return None
        for w in job.warnings:
            self.report({"WARNING"}, w)
        return job

    def finish(self, context, job) -> set:
        try:
            actions = job.apply()
        except (ReferenceError, ValueError, RuntimeError, OSError) as e:
            return self.write_failed(e)
        return self.written(context, job, actions)

    def write_failed(self, e) -> set:
        if isinstance(e, ReferenceError):
            self.report(
                {"ERROR"},
                "the armature or its action was deleted while generating; nothing written",
            )
        else:
            self.report({"ERROR"}, f"writing the result failed: {e}")
        return {"CANCELLED"}

    def written(self, context, job, actions) -> set:
        self.show_result(context, job, actions)
        tl = job.timeline
        self.report(
            {"INFO"},
            f"generated frames {tl.prompt_end + 1}-{tl.prompt_end + tl.frames} "
            f"({len(actions)} variation(s)) in {job.seconds:.2f} s; action "
            f"'{actions[0].name}'",
        )
        for line in (job.contact_summary(), job.leg_ik_note()):
            if line:
                self.report({"INFO"}, line)
        return {"FINISHED"}

    def show_result(self, context, job, actions) -> None:
        """The panel's list of variations; for the panel's button, the playback range and
        the current frame on the continuation (same undo step as the actions)."""
        settings = getattr(context.scene, "dancelm", None)
        if settings is not None:
            variations.record(settings, job.obj, actions, job.settings.seed)
        if self.shows_result:
            prefs = preferences.get(context)
            tl = job.timeline
            scene_range.show_continuation(
                context.scene,
                tl.prompt_end + 1,
                tl.prompt_end + tl.frames,
                use_preview=prefs is not None and prefs.extend_range == "PREVIEW",
            )

    def execute(self, context):
        if status["running"]:  # a script's call while the UI's run samples: never two at once
            self.report({"ERROR"}, "a generation is already running")
            return {"CANCELLED"}
        job = self.prepare(context)
        if job is None:
            return {"CANCELLED"}
        try:
            job.run()
        except (ValueError, RuntimeError) as e:  # the native module's checks (sampling, ...)
            self.report({"ERROR"}, f"generation failed: {e}")
            return {"CANCELLED"}
        return self.finish(context, job)

    # --- interactive: a background thread, progress, ESC or Cancel ----------------------
    def invoke(self, context, event):
        if status["running"]:
            self.report({"ERROR"}, "a generation is already running")
            return {"CANCELLED"}
        if bpy.app.background:
            return self.execute(context)
        job = self.prepare(context)
        if job is None:
            return {"CANCELLED"}
        self._job = job
        self._cancel = native().CancelToken()
        self._error = None
        self._writer = None  # job.apply_steps() once the sampler is done
        tl = job.timeline
        progress.begin(tl.model_frames, tl.frames, tl.step, self._cancel)

        def on_progress(done, total):
            progress.update(done, total)
            return True

        def work():
            try:
                job.run(progress=on_progress, cancel=self._cancel)
            except Exception as e:  # reported on the main thread
                self._error = e

        self._thread = threading.Thread(target=work, name="dancelm-generate", daemon=True)
        self._thread.start()
        wm = context.window_manager
        wm.progress_begin(0, max(1, status["total"]))
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        self._started = time.perf_counter()
        progress.redraw(context)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        progress.end()
        progress.redraw(context)

    def cancel(self, context):
        """The window manager ends the modal run (a file is loaded, Blender quits)."""
        self._cancel.cancel()
        self._thread.join()
        if self._writer is not None:
            self._writer.close()  # undoes what was written
        self._end(context)

    # Seconds of key writing per timer tick: the UI redraws (and takes ESC) between ticks.
    WRITE_SLICE_S = 0.2

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._cancel.cancel()
            status["message"] = "cancelling"
            if self._writer is not None:  # cancelled while writing: nothing stays
                self._writer.close()
                self._end(context)
                self.report({"WARNING"}, "generation cancelled; nothing changed")
                return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        context.window_manager.progress_update(status["done"])
        progress.redraw(context)
        if self._writer is not None:
            return self.write_some(context)
        if self._thread.is_alive():
            return {"RUNNING_MODAL"}
        if self._error is not None:
            self._end(context)
            if isinstance(self._error, native().Cancelled):
                self.report({"WARNING"}, "generation cancelled; nothing changed")
            else:
                self.report({"ERROR"}, f"generation failed: {self._error}")
            return {"CANCELLED"}
        self._writer = self._job.apply_steps()
        return self.write_some(context)

    def write_some(self, context) -> set:
        """Writes the result for about WRITE_SLICE_S, then hands the UI back until the next
        tick; at the end, reports as a run without a window does."""
        t0 = time.perf_counter()
        try:
            while time.perf_counter() - t0 < self.WRITE_SLICE_S:
                what, done, total = next(self._writer)
                status["message"] = f"{what} {done}/{total}"
        except StopIteration:
            self._writer = None
            self._end(context)
            return self.written(context, self._job, self._job.actions)
        except (ReferenceError, ValueError, RuntimeError, OSError) as e:
            self._writer = None
            self._end(context)
            return self.write_failed(e)
        progress.redraw(context)
        return {"RUNNING_MODAL"}


# The generation parameters (core/params; soft limits, so that a script's bad value gets the
# native module's error) and one text property per conditioning group.
_Generate.__annotations__.update(param_props.annotations(hard_limits=False))
# The Music box's settings: music_source, music_bpm, music_first_beat, music_beats_file.
_Generate.__annotations__.update(music_panel.operator_annotations())
_Generate.__annotations__.update(
    {
        g: bpy.props.StringProperty(
            name=g.capitalize(),
            default="",
            description=f"The {g} to condition on (a value of the model's); empty: none",
        )
        for g in CONDITION_GROUPS
    }
)


class DANCELM_OT_generate_continuation(_Generate, bpy.types.Operator):
    bl_idname = "dancelm.generate_continuation"
    bl_label = "Generate continuation"
    # The tooltip: Blender's default for it, the docstring, would not fit in 100 columns.
    bl_description = (
        "Continue the armature's dance with the DanceLM model: "
        "writes each variation as a new action"
    )
    bl_options = {"REGISTER", "UNDO"}


class DANCELM_OT_generate_from_panel(_Generate, bpy.types.Operator):
    bl_idname = "dancelm.generate_from_panel"
    bl_label = "Generate continuation"
    # The tooltip: Blender's default for it, the docstring, would not fit in 100 columns.
    bl_description = (
        "Continue the armature's dance (each variation a new action) and show it: "
        "range to its end, frame at its start"
    )
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}
    shows_result = True


classes = (DANCELM_OT_generate_continuation, DANCELM_OT_generate_from_panel) + progress.classes
