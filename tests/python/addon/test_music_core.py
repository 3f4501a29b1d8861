"""The add-on's bpy-free music logic (addon/dancelm/core/music.py): which strips count, the
mix as the scene plays the strips (offset, trimmed, sped up), beats from the mix, from
markers, from a file and from a typed tempo on the scene's frames, the fold into the
model's tempo range, and the conversion to the sampler's timeline."""

import numpy as np
import pytest

from dancelm.core import music
from dancelm_tools import synth_audio as sa

FPS = 24.0


def test_which_strips_count():
    base = dict(name="s", frame_start=1, final_start=1, final_end=100)
    assert music.why_not_counted(music.Strip(**base)) == ""
    assert "muted" in music.why_not_counted(music.Strip(**base, muted=True))
    assert "volume 0" in music.why_not_counted(music.Strip(**base, volume=0.0))
    assert music.mix_strips([(music.Strip(**base, muted=True), np.ones(10), 8000)], FPS) is None


def test_mix_places_offset_trimmed_and_sped_up_strips():
    rate = 1000
    click = np.zeros(rate * 4)
    click[[1000, 2000]] = 1.0  # clicks at the sound's seconds 1 and 2
    # Strip A: sound second 0 at scene frame 49 (2 s in), heard from frame 49 on.
    a = music.Strip("a", frame_start=49, final_start=49, final_end=49 + 96)
    # Strip B: twice as fast, sound second 0 at frame 1, heard from frame 13 (trimmed).
    b = music.Strip("b", frame_start=1, final_start=13, final_end=1 + 48, speed=2.0)
    mix = music.mix_strips([(a, click, rate), (b, 0.5 * click, rate)], FPS, rate=rate)
    assert mix.first_frame == 13 and mix.strips == ["a", "b"]
    loud = mix.frame_of(np.flatnonzero(mix.samples > 0.25) / rate)
    # a: seconds 1, 2 at frames 49 + 24, 49 + 48; b: seconds 1, 2 at frames 1 + 12, 1 + 24.
    assert np.allclose(sorted(loud), [13, 25, 73, 97], atol=0.05)


def test_beats_of_a_mix_on_scene_frames():
    track = sa.drums(118.0, 0.37, seconds=10.0, rate=22050)
    strip = music.Strip("song", frame_start=10, final_start=10, final_end=10 + 240)
    beats = music.beats_of_mix(music.mix_strips([(strip, track.samples, track.rate)], FPS))
    truth = 10 + track.beats[:-1] * FPS
    assert max(np.min(np.abs(np.array(beats.scene_frames) - t)) for t in truth) < 0.03 * FPS
    assert beats.summary() == "118 BPM, first beat at frame 18.9"


def test_markers_file_tempo_and_the_fold(tmp_path):
    # Markers every 8 frames at 24 fps: 180 BPM, halved to 90 (every other beat kept).
    m = music.beats_of_markers([1, 9, 17, 25, 33, 9], FPS)
    assert m.bpm == pytest.approx(90.0) and m.detected_bpm == pytest.approx(180.0)
    assert m.scene_frames == [1, 17, 33]
    assert "halved to 90 BPM" in m.message
    assert m.summary() == "90 BPM, first beat at frame 1 (detected 180)"
    with pytest.raises(ValueError, match="at least two timeline markers"):
        music.beats_of_markers([5], FPS)
    path = tmp_path / "beats.txt"
    path.write_text("0.5\n1.0\n1.5\n2.0\n")
    f = music.beats_of_file(str(path), scene_start=1, fps=FPS)
    assert f.scene_frames == [13.0, 25.0, 37.0, 49.0] and f.bpm == pytest.approx(120.0)
    t = music.beats_of_tempo(70.0, 12.0, FPS)
    assert t.bpm == 140.0 and "doubled" in t.message
    with pytest.raises(ValueError, match="tempo 0"):
        music.beats_of_tempo(0.0, 1.0, FPS)


def test_sampler_timeline():
    beats = music.Beats([13.0, 25.0, 37.0], 120.0, 120.0, "", "a file")
    # Model frames (30 fps) from scene frame 1.6 (the prompt's first model frame).
    s = music.sampler_beats(beats, 1.6, FPS, 30.0)
    assert s.kwargs() == {"beat_frames": pytest.approx([14.25, 29.25, 44.25])}
    tempo = music.sampler_beats(music.beats_of_tempo(118.0, 12.0, FPS), 1.6, FPS, 30.0)
    assert tempo.kwargs() == {"bpm": 118.0, "first_beat": pytest.approx(13.0)}
    assert music.sampler_beats(None, 1.0, FPS, 30.0).kwargs() == {}
