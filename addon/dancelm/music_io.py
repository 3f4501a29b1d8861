"""The Blender side of the music (core/music.py has the logic): the scene's sound strips
read as core.music.Strip, their samples through Blender's own `aud` module, and the beats
a run follows from the source the animator picked (the scene's sound, timeline markers, a
file of beat times or a typed tempo).

One code path for Blender 3.4 (`sequence_editor.sequences_all`, a strip's `speed_factor`)
and 4.4+ (`strips_all`, `sound_offset`, channel mutes in `sequence_editor.channels`).
Retiming keys (4.x) are not read: a retimed strip counts at its unretimed speed.
"""

from __future__ import annotations

import os
import tempfile

import bpy

from .core import music


def scene_fps(scene) -> float:
    return scene.render.fps / scene.render.fps_base


def sound_strips(scene) -> list:
    """Every sound strip of the scene, in meta strips too."""
    ed = scene.sequence_editor
    if ed is None:
        return []
    every = ed.strips_all if hasattr(ed, "strips_all") else ed.sequences_all
    return [s for s in every if s.type == "SOUND"]


def strip_of(strip, scene) -> music.Strip:
    ed = scene.sequence_editor
    channels = getattr(ed, "channels", None)  # 3.0+: channel mutes
    channel_muted = bool(channels is not None and channels[strip.channel].mute)
    return music.Strip(
        name=strip.name,
        frame_start=float(strip.frame_start),
        final_start=int(strip.frame_final_start),
        final_end=int(strip.frame_final_end),
        speed=float(getattr(strip, "speed_factor", 1.0)),
        sound_offset=float(getattr(strip, "sound_offset", 0.0)),
        volume=float(strip.volume),
        muted=bool(strip.mute) or channel_muted,
    )


def read_samples(strip):
    """(samples (n, channels) float32, rate) of a strip's sound, packed sounds too."""
    import aud  # Blender's audio module: only inside Blender

    sound = strip.sound
    if sound is None:
        raise ValueError(f"sound strip '{strip.name}' has no sound")
    if sound.packed_file is not None:
        fd, path = tempfile.mkstemp(suffix=os.path.splitext(sound.filepath)[1] or ".wav")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(sound.packed_file.data)
            return _decode(aud, path, strip.name)
        finally:
            os.remove(path)
    path = bpy.path.abspath(sound.filepath)
    if not os.path.isfile(path):
        raise ValueError(f"sound strip '{strip.name}': file '{path}' not found")
    return _decode(aud, path, strip.name)


def _decode(aud, path: str, name: str):
    try:
        sound = aud.Sound(path)
        data = sound.data()
    except Exception as e:  # aud reports any decoder failure as a plain error
        hint = ""
        if "numpy" in str(e):  # aud hands samples over through Blender's own numpy
            hint = (
                " (Blender imported another numpy than its own: start Blender from a shell "
                "without an activated Python virtual environment)"
            )
        raise ValueError(f"sound strip '{name}': cannot read '{path}': {e}{hint}") from None
    return data, float(sound.specs[0])


def scene_mix(scene) -> music.Mix | None:
    """The counted sound strips mixed as the scene plays them (None: none counts)."""
    fps = scene_fps(scene)
    strips = []
    for s in sound_strips(scene):
        placed = strip_of(s, scene)
        if music.why_not_counted(placed):
            continue
        samples, rate = read_samples(s)
        strips.append((placed, samples, rate))
    return music.mix_strips(strips, fps)


def beats_of_scene(
    scene, source: str, bpm: float = 0.0, first_beat: float = 1.0, beats_file: str = ""
) -> music.Beats | None:
    """The beats of `source` (core.music.SOURCES) on the scene's frames; None for "NONE".
    ValueError naming what is missing or wrong."""
    fps = scene_fps(scene)
    if source == "NONE":
        return None
    if source == "TEMPO":
        return music.beats_of_tempo(bpm, first_beat, fps)
    if source == "MARKERS":
        return music.beats_of_markers([m.frame for m in scene.timeline_markers], fps)
    if source == "FILE":
        if not beats_file:
            raise ValueError("beats from a file: no file given")
        return music.beats_of_file(bpy.path.abspath(beats_file), scene.frame_start, fps)
    if source == "SCENE":
        mix = scene_mix(scene)
        if mix is None:
            found = sound_strips(scene)
            reasons = [music.why_not_counted(strip_of(s, scene)) for s in found]
            raise ValueError(
                "the scene has no sound strip that plays"
                + (f" ({'; '.join(r for r in reasons if r)})" if found else "")
            )
        return music.beats_of_mix(mix)
    raise ValueError(f"unknown music source '{source}' (one of {', '.join(music.SOURCES)})")
