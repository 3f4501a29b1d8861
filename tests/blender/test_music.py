"""The Music box's plumbing in both Blenders: a scene with a drum track placed at a frame
offset and a muted strip at another tempo; the muted one does not count, the detected
tempo and beats are the track's on the scene's frames, and a run of the operator with
"Follow the scene's sound" hands those beats to the sampler on its own timeline (model
frames from the prompt's first model frame). How well a dance follows them is measured in
evaluate.py on a trained model."""

import numpy as np
import pytest

BPM, FIRST_BEAT, STRIP_FRAME, FPS = 118.0, 0.37, 10, 24


def test_scene_sound_reaches_the_sampler(blender, addon_zip, tiny_model, beat_model, tmp_path):
    r = blender.scenario(
        "music_strip",
        {
            "zip": str(addon_zip),
            "model": str(tiny_model),
            "beat_model": str(beat_model),
            "folder": str(tmp_path),
            "fps": FPS,
            "bpm": BPM,
            "first_beat": FIRST_BEAT,
            "strip_frame": STRIP_FRAME,
        },
        tmp_path,
    )
    assert sorted(r["strips"]) == ["muted", "song"]
    assert r["counted"] == ["song"]
    assert r["detect"] == ["FINISHED"]
    assert r["bpm"] == pytest.approx(BPM, rel=0.01)
    first = STRIP_FRAME + FIRST_BEAT * FPS
    assert r["detected"] == f"118 BPM, first beat at frame {first:.1f}", r["detected"]

    # Every true beat (but the last, cut by the track's end) within 30 ms on scene frames.
    found = np.array(r["scene_beat_frames"])
    truth = np.array(r["true_scene_beat_frames"])[:-1]
    assert max(np.min(np.abs(found - t)) for t in truth) < 0.030 * FPS

    # The same beats on the sampler's timeline: model frames from the prompt's first one.
    kwargs = r["sampler_kwargs"]
    assert set(kwargs) == {"beat_frames"}
    expected = (found - r["prompt_origin"]) * r["model_fps"] / FPS
    assert np.allclose(kwargs["beat_frames"], expected)
    # A frame model with beat inputs follows them and records them on the new action; a flat
    # GPT refuses them by name and writes nothing.
    assert r["with_beat_inputs"]["ret"] == ["FINISHED"], r["with_beat_inputs"]["error"]
    assert r["with_beat_inputs"]["metadata_beats"].startswith("118 BPM")
    assert r["flat"]["ret"] == ["CANCELLED"]
    assert "bpm / beat_frames / frame_bpm: a flat GPT takes no beats" in r["flat"]["error"]
    assert r["flat"]["metadata_beats"] is None
