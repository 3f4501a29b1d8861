"""Where the model's frames fall on the scene's timeline (no bpy here, so it is testable
anywhere).

The model runs at its own fps (the tokenizer's), the scene at another. The prompt is
sampled backwards from the prompt's last frame in steps of scene_fps / model_fps scene
frames, so its last sample lands exactly on that frame; generated model frame g (0-based)
lies g + 1 steps after it. The controlled joints are read on the same grid, extended over
the generated range. Results are resampled back onto whole scene frames
prompt_end + 1 .. prompt_end + frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Timeline:
    prompt_start: int
    prompt_end: int
    frames: int  # scene frames to generate
    scene_fps: float
    model_fps: float

    @property
    def step(self) -> float:
        """Scene frames per model frame."""
        return self.scene_fps / self.model_fps

    @property
    def prompt_frames(self) -> int:
        """Model frames sampled from the prompt range."""
        return int(math.floor((self.prompt_end - self.prompt_start) / self.step + 1e-9)) + 1

    @property
    def model_frames(self) -> int:
        """Model frames to generate: enough to cover the scene frames, plus one so the last
        scene frame is interpolated rather than extrapolated."""
        return int(math.ceil(self.frames / self.step - 1e-9)) + 1

    def prompt_times(self) -> list:
        p = self.prompt_frames
        return [self.prompt_end - (p - 1 - k) * self.step for k in range(p)]

    def control_times(self) -> list:
        """Scene times of the prompt samples followed by the generated model frames."""
        return self.prompt_times() + [
            self.prompt_end + (g + 1) * self.step for g in range(self.model_frames)
        ]

    def output_frames(self) -> list:
        return list(range(self.prompt_end + 1, self.prompt_end + self.frames + 1))

    def model_frame_at(self, scene_frame: float) -> int:
        """The generated model frame (0-based) nearest a scene frame of the continuation."""
        g = round((scene_frame - self.prompt_end) / self.step) - 1
        return min(max(g, 0), self.model_frames - 1)


def make_timeline(
    prompt_start: int, prompt_end: int, frames: int, scene_fps: float, model_fps: float
) -> Timeline:
    if frames < 1:
        raise ValueError(f"frames to generate must be at least 1 (got {frames})")
    if prompt_end < prompt_start:
        raise ValueError(
            f"the prompt range {prompt_start}..{prompt_end} is empty (its end is before its start)"
        )
    if not (scene_fps > 0 and math.isfinite(scene_fps)):
        raise ValueError(f"the scene frame rate {scene_fps} is not positive")
    return Timeline(
        int(prompt_start), int(prompt_end), int(frames), float(scene_fps), float(model_fps)
    )
