"""A generation's progress, as the panel and Blender's status bar show it: frames done of the
frames asked, the time left, and a Cancel button (ESC cancels too).

The operator's modal run (operators.py) calls begin() and end() on the main thread; the
sampler's progress callback calls update() from its thread. Blender 4.0+ draws the bar with
UILayout.progress; Blender 3.4 with a read-only percentage slider
(WindowManager.dancelm_progress).
"""

from __future__ import annotations

import math
import time

import bpy

from . import text_fit

# The run in progress (one at a time). `total`: model frames; `frames`: scene frames asked.
state = {
    "running": False,
    "done": 0,
    "total": 0,
    "frames": 0,
    "step": 1.0,
    "started": 0.0,
    "first_at": None,
    "last_at": None,
    "message": "",
    "cancel": None,
}


def begin(total: int, frames: int, step: float, cancel=None) -> None:
    state.update(
        running=True,
        done=0,
        total=max(1, int(total)),
        frames=int(frames),
        step=float(step),
        started=time.perf_counter(),
        first_at=None,
        last_at=None,
        message="",
        cancel=cancel,
    )


def update(done: int, total: int) -> None:
    """The sampler's progress callback (any thread)."""
    now = time.perf_counter()
    if state["first_at"] is None:
        state["first_at"] = now
    state["done"], state["total"], state["last_at"] = int(done), max(1, int(total)), now


def end() -> None:
    state.update(running=False, cancel=None)


def fraction() -> float:
    return min(1.0, state["done"] / state["total"]) if state["total"] else 0.0


def scene_frames_done() -> int:
    """Model frames done, as scene frames of the continuation."""
    if state["done"] >= state["total"]:
        return state["frames"]
    return min(state["frames"], int(math.floor(state["done"] * state["step"] + 1e-9)))


def seconds_left():
    """Estimated seconds to the end (None before two frames are done): the time per frame
    since the first frame (which also carries the prompt's prefill)."""
    done, first, last = state["done"], state["first_at"], state["last_at"]
    if done < 2 or first is None or last is None or last <= first:
        return None
    return (last - first) / (done - 1) * (state["total"] - done)


def time_text(seconds) -> str:
    if seconds is None:
        return "starting"
    if seconds < 60:
        return f"{max(1, round(seconds))} s left"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d} left"


def summary() -> str:
    """ "36/120 frames, 12 s left"."""
    if state["message"]:
        return state["message"]
    return f"{scene_frames_done()}/{state['frames']} frames, {time_text(seconds_left())}"


def _bar(layout, context, text: str) -> None:
    if hasattr(layout, "progress"):  # Blender 4.0+
        layout.progress(factor=fraction(), type="BAR", text=text)
    else:
        layout.prop(context.window_manager, "dancelm_progress", text="", slider=True)
        layout.label(text=text)


def draw(layout, context) -> None:
    """The panel's progress box: the bar with frames and time left, and Cancel."""
    col = layout.column(align=True)
    _bar(col, context, summary())
    col.operator("dancelm.cancel_generation", text="Cancel (Esc)", icon="CANCEL")


def draw_status_bar(self, context) -> None:
    """Appended to Blender's status bar (STATUSBAR_HT_header): shown while a run is going."""
    if not state["running"]:
        return
    row = self.layout.row(align=True)
    row.label(text="DanceLM", icon="ARMATURE_DATA")
    bar = row.row(align=True)
    text = summary()
    if hasattr(bar, "progress"):  # Blender 4.0+
        bar.ui_units_x = 12
        bar.progress(factor=fraction(), type="BAR", text=text)
    else:
        bar.ui_units_x = 4
        bar.prop(context.window_manager, "dancelm_progress", text="", slider=True)
        label = row.row()  # a header guesses a label's width: give it the text's
        label.ui_units_x = (
            text_fit.measure(text, text_fit.ui_scale(context)) / text_fit.ui_scale(context) + 24
        ) / 20
        label.label(text=text)
    row.operator("dancelm.cancel_generation", text="", icon="CANCEL")


def redraw(context) -> None:
    """Redraws the 3D views (the panel) and the status bar."""
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()
    workspace = getattr(context, "workspace", None)
    if workspace is not None:
        workspace.status_text_set(None)  # no text of ours: this only redraws the status bar


class DANCELM_OT_cancel_generation(bpy.types.Operator):
    """Stop the running generation; nothing in the scene changes"""

    bl_idname = "dancelm.cancel_generation"
    bl_label = "Cancel generation"

    @classmethod
    def poll(cls, context):
        return state["running"]

    def execute(self, context):
        if state["cancel"] is not None:
            state["cancel"].cancel()
        state["message"] = "cancelling"
        return {"FINISHED"}


classes = (DANCELM_OT_cancel_generation,)


def register() -> None:
    bpy.types.WindowManager.dancelm_progress = bpy.props.FloatProperty(
        name="Progress",
        subtype="PERCENTAGE",
        min=0.0,
        max=100.0,
        precision=0,
        get=lambda self: 100.0 * fraction(),
        description="Frames generated so far",
    )
    bpy.types.STATUSBAR_HT_header.append(draw_status_bar)


def unregister() -> None:
    bpy.types.STATUSBAR_HT_header.remove(draw_status_bar)
    del bpy.types.WindowManager.dancelm_progress
