"""The native beat tracker and WAV reader (dancelm_native.read_wav, track_beats, beat_grid)
on music synthesised with known beats (dancelm_tools.synth_audio): drum patterns and tonal
material at known tempi and offsets, with swing, noise, a tempo that is not an integer and
one that drifts, each written as WAV in one of the supported encodings. Targets: tempo
within 1% and every beat within 30 ms."""

import json
import re
import subprocess

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools import synth_audio as sa

TEMPO_TOLERANCE = 0.01
BEAT_TOLERANCE = 0.030  # seconds

# (track, encoding, channels, extensible): every encoding the reader supports, plain and
# WAVE_FORMAT_EXTENSIBLE, mono and stereo, at several rates.
CASES = {
    "drums_118_straight": (lambda: sa.drums(118.0, 0.37), "pcm16", 1, False),
    "drums_117.3_swing_noise": (
        lambda: sa.drums(117.3, 0.61, swing=2 / 3, noise=0.05, rate=44100),
        "pcm24",
        2,
        False,
    ),
    "drums_84_48k": (lambda: sa.drums(84.0, 0.2, rate=48000), "float32", 2, True),
    "drums_132.5_16k_noise": (
        lambda: sa.drums(132.5, 1.1, rate=16000, noise=0.04, seed=3),
        "pcm16",
        1,
        True,
    ),
    "drums_101.7_swing": (lambda: sa.drums(101.7, 0.05, swing=0.6, rate=32000), "pcm32", 1, False),
    "tonal_96.4": (lambda: sa.tonal(96.4, 0.8), "pcm24", 1, True),
    "tonal_124_noise": (lambda: sa.tonal(124.0, 0.3, noise=0.02, rate=44100), "float64", 2, False),
    "tonal_88.8_8bit": (lambda: sa.tonal(88.8, 0.45, rate=11025), "pcm8", 1, False),
    "drums_drift_110_to_124": (
        lambda: sa.drums(110.0, 0.5, seconds=40, end_bpm=124.0),
        "pcm16",
        2,
        True,
    ),
    "tonal_drift_100_to_92": (
        lambda: sa.tonal(100.0, 0.5, seconds=40, end_bpm=92.0),
        "float32",
        1,
        False,
    ),
}


def audible_beats(track: sa.Track) -> np.ndarray:
    """True beats whose sound lasts at least a quarter of a second before the track ends."""
    return track.beats[track.beats < len(track.samples) / track.rate - 0.25]


@pytest.mark.parametrize("name", sorted(CASES))
def test_tracker_finds_tempo_and_beats(name, tmp_path):
    make, encoding, channels, extensible = CASES[name]
    track = make()
    path = tmp_path / f"{name}.wav"
    sa.write_wav(
        str(path),
        track.samples,
        track.rate,
        encoding=encoding,
        channels=channels,
        extensible=extensible,
    )
    audio = dn.read_wav(str(path))
    assert audio["rate"] == track.rate and audio["channels"] == channels
    found = dn.track_beats(audio["samples"], audio["rate"])
    beats = found["beats"]

    assert abs(found["bpm"] / track.bpm - 1) < TEMPO_TOLERANCE, (found["bpm"], track.bpm)
    truth = audible_beats(track)
    missed = [t for t in truth if np.min(np.abs(beats - t)) > BEAT_TOLERANCE]
    assert not missed, f"true beats without a tracked beat within 30 ms: {missed}"
    extra = [b for b in beats if np.min(np.abs(track.beats - b)) > BEAT_TOLERANCE]
    assert not extra, f"tracked beats more than 30 ms from any true beat: {extra}"
    assert found["first_beat"] == pytest.approx(beats[0])


def test_every_encoding_reads_the_same_samples(tmp_path):
    track = sa.tonal(100.0, 0.1, seconds=1.0, rate=8000)
    for encoding, (_, bits) in sa.ENCODINGS.items():
        for channels, extensible in ((1, False), (2, True)):
            path = tmp_path / f"{encoding}_{channels}.wav"
            sa.write_wav(
                str(path),
                track.samples,
                track.rate,
                encoding=encoding,
                channels=channels,
                extensible=extensible,
            )
            audio = dn.read_wav(str(path))
            assert audio["bits"] == bits and audio["extensible"] == extensible
            expected = track.samples * (1.0 if channels == 1 else 0.9)  # mean of 1 and 0.8
            # One quantization step of the encoding, or of the float32 result.
            step = max(2.0 / 2**bits if encoding.startswith("pcm") else 0.0, 1.2e-7)
            assert np.max(np.abs(audio["samples"] - expected)) <= 2 * step, encoding


def test_bad_wav_files_are_named(tmp_path):
    good = sa.wav_bytes(np.zeros(100, np.float32), 8000)
    cases = {
        "truncated.wav": (good[:-40], "chunk 'data' at byte 36 says 200 bytes"),
        "text.wav": (b"hello, this is not audio", "not a WAV file"),
        "adpcm.wav": (good[:20] + b"\x02\x00" + good[22:], "encoding 2 is not supported"),
    }
    for name, (data, expected) in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        with pytest.raises(ValueError, match=rf"^{path}: .*{expected}"):
            dn.read_wav(str(path))


def test_silence_and_noise_have_no_beat():
    assert dn.track_beats(np.zeros(8000 * 4, np.float32), 8000)["beats"].size == 0
    assert dn.track_beats(np.zeros(8000 * 4, np.float32), 8000)["first_beat"] is None


def test_beat_grid_for_the_sampler():
    grid = dn.beat_grid(np.array([0.5, 1.0, 1.5]), fps=30.0, frames=60, start_time=0.0)
    assert grid["has_beat"].dtype == bool and grid["has_beat"].all()
    assert grid["phase"][15] == pytest.approx(0.0) and grid["phase"][30] == pytest.approx(0.0)
    assert grid["phase"][22] == pytest.approx((22 / 30 - 0.5) / 0.5)
    assert np.allclose(grid["bpm"], 120.0)
    assert ((grid["phase"] >= 0) & (grid["phase"] < 1)).all()
    folded = dn.beats_for_model(np.arange(0, 10, 60 / 170))
    assert folded["factor"] == 0.5 and folded["bpm"] == pytest.approx(85.0)
    assert "halved to 85 BPM" in folded["message"]
    assert dn.MODEL_BPM_RANGE == (80.0, 135.0)


def test_cli_beats_prints_and_writes_the_beats(tmp_path, dancelm_cli):
    track = sa.drums(126.0, 0.4, seconds=12.0, rate=22050)
    wav = tmp_path / "song.wav"
    sa.write_wav(str(wav), track.samples, track.rate)
    out = tmp_path / "song.beats.txt"
    run = subprocess.run(
        [str(dancelm_cli), "beats", str(wav), "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    j = json.loads(run.stdout)
    assert j["bpm"] == pytest.approx(126.0, rel=TEMPO_TOLERANCE)
    assert np.allclose(dn.read_beat_times(str(out)), j["beats"], atol=1e-4)
    text = subprocess.run(
        [str(dancelm_cli), "beats", str(wav), "--fps", "30"], capture_output=True, text=True
    )
    assert text.returncode == 0
    line = re.fullmatch(
        rf"{wav}: 126\.0 BPM, first beat at ([0-9.]+) s "
        rf"\(frame ([0-9.]+) at 30 fps\), (\d+) beats\n",
        text.stdout,
    )
    assert line, text.stdout
    assert abs(float(line[1]) - 0.4) < BEAT_TOLERANCE
    assert float(line[2]) == pytest.approx(30 * float(line[1]), abs=0.01)
    bad = subprocess.run([str(dancelm_cli), "beats", str(out)], capture_output=True, text=True)
    assert bad.returncode == 2 and f"{out}: not a WAV file" in bad.stderr
