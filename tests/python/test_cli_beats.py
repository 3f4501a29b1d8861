"""`dancelm generate`'s beat options (docs/MUSIC.md): --bpm B [--first-beat F], --audio
FILE.wav and --beats FILE, checked and turned into the request's beats (a tempo outside
80-135 BPM folded, and said). On a random frame-level model with beat inputs the beats
reach the sampler (the same seed with beats gives another dance than without); a model
without them refuses beats by name."""

import subprocess

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools import synth_audio as sa
from dancelm_tools.random_model import make_model

SAMPLER_TAKES_BEATS = "beat_frames" in (dn.Model.generate.__doc__ or "")


@pytest.fixture(scope="module")
def plain_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "plain.safetensors"
    make_model("frame-tiny", 1, str(path))
    return path


@pytest.fixture(scope="module")
def beat_model(tmp_path_factory):
    if not SAMPLER_TAKES_BEATS:
        pytest.skip("the native sampler takes no beats in this build (Model.generate)")
    path = tmp_path_factory.mktemp("models") / "beats.safetensors"
    make_model("frame-tiny", 1, str(path), beat_inputs=True)
    return path


def generate(cli, model, out, *options):
    return subprocess.run(
        [
            str(cli),
            "generate",
            str(model),
            "--frames",
            "12",
            "--out",
            str(out),
            "--quiet",
            "--seed",
            "4",
            *options,
        ],
        capture_output=True,
        text=True,
    )


@pytest.mark.xfail(
    reason="known bug at the stop of 2026-12-21: with the request's beats on main, "
    "dancelm generate --bpm/--audio/--beats still samples as without beats (cli_beats fills "
    "no request field); to be wired next",
    strict=True,
)
def test_beat_options_reach_the_sampler(tmp_path, dancelm_cli, beat_model):
    with_beats = beat_model
    track = sa.drums(172.0, 0.3, seconds=6.0, rate=16000)  # 172: halved to 86
    wav = tmp_path / "song.wav"
    sa.write_wav(str(wav), track.samples, track.rate)
    beats = tmp_path / "song.beats.txt"
    beats.write_text("".join(f"{t:.4f}\n" for t in track.beats))
    runs = {
        "none": (),
        "bpm": ("--bpm", "118", "--first-beat", "2.5"),
        "audio": ("--audio", str(wav)),
        "beats": ("--beats", str(beats)),
    }
    motion = {}
    for name, options in runs.items():
        out = tmp_path / f"{name}.bvh"
        done = generate(dancelm_cli, with_beats, out, *options)
        assert done.returncode == 0, done.stderr
        motion[name] = np.asarray(dn.read_bvh(str(out)).rotations)
    # The beats change what is sampled, whichever way they are given.
    for name in ("bpm", "audio", "beats"):
        assert not np.allclose(motion["none"], motion[name]), name


def test_beat_options_say_what_they_did(tmp_path, dancelm_cli, beat_model):
    out = tmp_path / "o.bvh"
    shown = generate(dancelm_cli, beat_model, out, "--bpm", "172")
    assert shown.returncode == 0, shown.stderr
    # --quiet keeps the fold's line out: without it the user is told.
    loud = subprocess.run(
        [
            str(dancelm_cli),
            "generate",
            str(beat_model),
            "--frames",
            "4",
            "--out",
            str(out),
            "--bpm",
            "172",
        ],
        capture_output=True,
        text=True,
    )
    assert "--bpm: 172 BPM is outside the 80-135 BPM the model learned: halved to 86 BPM" in (
        loud.stderr
    )


def test_bad_beat_options_are_refused_by_name(tmp_path, dancelm_cli, plain_model):
    out = tmp_path / "o.bvh"
    bad = {
        ("--bpm", "118", "--beats", "x.txt"): "--bpm, --audio and --beats are alternatives",
        ("--first-beat", "3"): "--first-beat F goes with --bpm B",
        ("--bpm", "-5"): "--bpm must be 0 (no beat) to 1000",
        ("--audio", str(tmp_path / "none.wav")): f"{tmp_path / 'none.wav'}: cannot open",
    }
    for options, message in bad.items():
        done = generate(dancelm_cli, plain_model, out, *options)
        assert done.returncode == 2 and message in done.stderr, (options, done.stderr)
    # A model without beat inputs (or a sampler without beats) refuses them by name.
    refused = generate(dancelm_cli, plain_model, out, "--bpm", "118")
    assert refused.returncode == 2 and "beat" in refused.stderr, refused.stderr
    assert not out.exists()
    assert generate(dancelm_cli, plain_model, out, "--bpm", "0").returncode == 0  # 0: no beat
