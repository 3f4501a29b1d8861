"""The beats a generation follows, without bpy: which of the scene's sound strips count and
how the scene plays them, their mix, the tracked beats on the scene's frames, beats from
timeline markers or a file of beat times, a typed tempo, the folding of a tempo into the
range the model learned, and the conversion to the sampler's timeline.

Timelines: the add-on works in scene frames. A strip plays its sound's second s at scene
frame `frame_start + (s - sound_offset) * fps / speed` and is heard from `frame_final_start`
up to (not including) `frame_final_end`. A file of beat times counts its seconds from the
scene's first frame (`scene.frame_start`). The sampler counts model frames from the
prompt's first model frame (docs/FORMAT.md 5.2; core/timeline samples the prompt backwards
from its last frame, so that is `Timeline.prompt_times()[0]`): model frame m is scene frame
`origin + m * scene_fps / model_fps`.

music_io.py reads the strips and their samples in Blender (aud) and calls this module; the
native module tracks the beats (dancelm_native.track_beats) and folds the tempo.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .native_loader import native

MIX_RATE = 22050  # the strips are mixed at this rate for the tracker (it needs < 11 kHz)
SOURCES = ("NONE", "SCENE", "MARKERS", "FILE", "TEMPO")


@dataclass
class MusicSettings:
    """The Music box's settings of one run (the operator's music_* properties)."""

    source: str = "NONE"  # one of SOURCES
    bpm: float = 120.0  # TEMPO: the typed tempo
    first_beat: float = 1.0  # TEMPO: the scene frame of a beat
    beats_file: str = ""  # FILE: a file of beat times


@dataclass
class Strip:
    """A sound strip as the scene plays it (music_io.strip_of reads these from Blender)."""

    name: str
    frame_start: float  # the scene frame where the sound's start (second 0) would play
    final_start: int  # first scene frame heard
    final_end: int  # the frame after the last heard
    speed: float = 1.0  # playback speed (sped-up strips > 1)
    sound_offset: float = 0.0  # seconds of the sound skipped at frame_start (Blender 4.x+)
    volume: float = 1.0
    muted: bool = False  # the strip's own mute, or its channel's


def why_not_counted(strip: Strip) -> str:
    """ "" when the strip counts toward the scene's music, else why not."""
    if strip.muted:
        return f"sound strip '{strip.name}' is muted"
    if strip.volume <= 0:
        return f"sound strip '{strip.name}' has volume 0"
    if strip.final_end <= strip.final_start:
        return f"sound strip '{strip.name}' is empty"
    if not strip.speed > 0:
        return f"sound strip '{strip.name}' has speed {strip.speed}"
    return ""


@dataclass
class Mix:
    samples: np.ndarray  # mono float32 at MIX_RATE
    first_frame: float  # the scene frame of samples[0]
    fps: float  # the scene's frames per second
    strips: list = field(default_factory=list)  # names of the strips mixed

    def frame_of(self, seconds):
        """Scene frames of times (seconds) in the mix."""
        return self.first_frame + np.asarray(seconds, dtype=np.float64) * self.fps


def mix_strips(strips_with_sound, fps: float, rate: int = MIX_RATE) -> Mix | None:
    """The counted strips' sounds mixed as the scene plays them: `strips_with_sound` is a list
    of (Strip, samples (n,) or (n, channels) float, the sound's rate). None when no strip
    counts."""
    if not fps > 0:
        raise ValueError(f"scene fps {fps} is not positive")
    counted = [(s, x, r) for s, x, r in strips_with_sound if not why_not_counted(s)]
    if not counted:
        return None
    first = min(s.final_start for s, _, _ in counted)
    last = max(s.final_end for s, _, _ in counted)
    n = int(np.ceil((last - first) / fps * rate))
    out = np.zeros(n, dtype=np.float64)
    for strip, samples, sound_rate in counted:
        x = np.asarray(samples, dtype=np.float64)
        mono = x.mean(axis=1) if x.ndim == 2 else x
        lo = int(np.floor((strip.final_start - first) / fps * rate))
        hi = min(n, int(np.ceil((strip.final_end - first) / fps * rate)))
        frames = first + np.arange(lo, hi) / rate * fps  # scene frame of each mix sample
        source = (frames - strip.frame_start) / fps * strip.speed + strip.sound_offset
        at = source * sound_rate
        inside = (at >= 0) & (at <= len(mono) - 1)
        out[lo:hi][inside] += strip.volume * np.interp(at[inside], np.arange(len(mono)), mono)
    return Mix(out.astype(np.float32), float(first), float(fps), [s.name for s, _, _ in counted])


@dataclass
class Beats:
    """Beats on the scene's frames, ready for the sampler once converted (model_beats)."""

    scene_frames: list  # beat positions in scene frames (fractions allowed), increasing
    bpm: float  # the tempo the model gets (folded)
    detected_bpm: float  # before folding
    message: str = ""  # the fold, for the user ("" when none)
    source: str = ""  # "scene sound", "markers", a file name, "typed tempo"

    def summary(self) -> str:
        """e.g. '118 BPM, first beat at frame 12' (the panel and the operator's report)."""
        text = f"{self.bpm:.0f} BPM, first beat at frame {first_frame_text(self.scene_frames)}"
        if abs(self.detected_bpm - self.bpm) > 1e-6:
            text += f" (detected {self.detected_bpm:.0f})"
        return text


def first_frame_text(frames) -> str:
    f = float(frames[0])
    return f"{f:.0f}" if abs(f - round(f)) < 0.05 else f"{f:.1f}"


def _folded(scene_frames, fps: float, source: str) -> Beats:
    """Beats on scene frames, their tempo folded into the model's range (native)."""
    frames = np.asarray(scene_frames, dtype=np.float64)
    if frames.size < 2:
        raise ValueError(f"{source}: fewer than two beats")
    if np.any(np.diff(frames) <= 0) or not np.all(np.isfinite(frames)):
        raise ValueError(f"{source}: beats must be finite and increasing")
    folded = native().beats_for_model(frames / fps)
    return Beats(
        [float(t * fps) for t in folded["beats"]],
        float(folded["bpm"]),
        float(folded["detected_bpm"]),
        folded["message"],
        source,
    )


def beats_of_mix(mix: Mix) -> Beats:
    """The tracked beats of the scene's sound on scene frames (ValueError: no steady beat)."""
    found = native().track_beats(mix.samples, MIX_RATE)
    if len(found["beats"]) < 2:
        raise ValueError(
            f"no steady beat found in the scene's sound ({', '.join(mix.strips)}): "
            "type a tempo instead"
        )
    return _folded(mix.frame_of(found["beats"]), mix.fps, "the scene's sound")


def beats_of_markers(marker_frames, fps: float) -> Beats:
    """Every timeline marker is a beat (duplicates at one frame count once)."""
    frames = sorted(set(float(f) for f in marker_frames))
    if len(frames) < 2:
        raise ValueError(
            f"beats from markers need at least two timeline markers, the scene has {len(frames)}"
        )
    return _folded(frames, fps, "timeline markers")


def beats_of_file(path: str, scene_start: int, fps: float) -> Beats:
    """A file of beat times (docs/FORMAT.md, "Beat times"), seconds from the scene's first
    frame."""
    seconds = native().read_beat_times(path)
    return _folded(scene_start + np.asarray(seconds) * fps, fps, path)


def beats_of_tempo(bpm: float, first_beat: float, fps: float) -> Beats:
    """A typed tempo with a beat at scene frame `first_beat`; the fold keeps that beat."""
    if not 0 < bpm <= 1000:
        raise ValueError(f"tempo {bpm} BPM: expected more than 0 and at most 1000")
    fold = native().fold_tempo(bpm)
    return Beats(
        [float(first_beat)], float(fold["bpm"]), float(bpm), fold["message"], "typed tempo"
    )


@dataclass
class SamplerBeats:
    """What the sampler gets (docs/FORMAT.md 5.2), on its timeline: model frames from the
    prompt's first frame. Either bpm with first_beat, or beat_frames."""

    bpm: float = 0.0
    first_beat: float = 0.0
    beat_frames: list = field(default_factory=list)

    def kwargs(self) -> dict:
        """The keyword arguments of Model.generate."""
        if self.beat_frames:
            return {"beat_frames": list(self.beat_frames)}
        if self.bpm > 0:
            return {"bpm": self.bpm, "first_beat": self.first_beat}
        return {}


def sampler_beats(beats: Beats | None, origin: float, scene_fps: float, model_fps: float):
    """Scene-frame beats on the sampler's timeline, whose frame 0 is scene frame `origin`
    (the prompt's first model frame: core.timeline.Timeline.prompt_times()[0])."""
    if beats is None:
        return SamplerBeats()
    scale = model_fps / scene_fps
    if beats.source == "typed tempo":
        return SamplerBeats(beats.bpm, (beats.scene_frames[0] - origin) * scale)
    return SamplerBeats(beat_frames=[(f - origin) * scale for f in beats.scene_frames])
