"""After a generation from the panel: the scene's playback range reaches the end of the
continuation, and the current frame jumps to its first frame, so pressing play shows it.
Called inside the operator, so it is part of the same undo step.

Which range: the scene's end frame, or (preference "Extend the preview range", or a preview
range already in use, which is what playback follows) the preview range. A range that
already reaches further is left as it is.
"""

from __future__ import annotations


def show_continuation(scene, first: int, last: int, use_preview: bool) -> dict:
    """Extends the range to `last`, sets the current frame to `first`; returns what changed
    ({"range": "scene"|"preview", "end": frame} plus "start" when the preview range was
    turned on)."""
    changed = {}
    if use_preview or scene.use_preview_range:
        if not scene.use_preview_range:
            scene.frame_preview_start = min(scene.frame_start, first)
            scene.frame_preview_end = last
            scene.use_preview_range = True
            changed["start"] = scene.frame_preview_start
        elif scene.frame_preview_end < last:
            scene.frame_preview_end = last
        changed.update(range="preview", end=scene.frame_preview_end)
    else:
        if scene.frame_end < last:
            scene.frame_end = last
        changed.update(range="scene", end=scene.frame_end)
    scene.frame_set(first)
    return changed
