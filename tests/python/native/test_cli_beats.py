"""`dancelm generate`'s beat options (docs/MUSIC.md): --bpm B [--first-beat F], --audio
FILE.wav and --beats FILE, checked and turned into the request's beats (a tempo outside
80-135 BPM folded, and said). On a frame-level model with beat inputs (weights spread out,
so that its outputs depend on its inputs: a fresh initialisation's do not) the beats reach
the sampler: the same seed with beats gives another dance than without, and the same dance
as Model.generate given the same beats, frame 0 the prompt's first frame (the first
generated frame without a prompt). A model without them refuses beats by name."""

import json
import subprocess

import numpy as np
import pytest
from frame_model_testing import write_spread_frame_model

import dancelm_native as dn
from dancelm_tools import synth_audio as sa
from dancelm_tools.random_model import make_model

SEED, FRAMES = 4, 12


@pytest.fixture(scope="module")
def plain_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "plain.safetensors"
    make_model("frame-tiny", 1, str(path))
    return path


@pytest.fixture(scope="module")
def beat_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "beats.safetensors"
    write_spread_frame_model(path, "frame-tiny", 1, beat_inputs=True)
    return path


def generate(cli, model, out, *options):
    return subprocess.run(
        [
            str(cli),
            "generate",
            str(model),
            "--frames",
            str(FRAMES),
            "--out",
            str(out),
            "--quiet",
            "--seed",
            str(SEED),
            *options,
        ],
        capture_output=True,
        text=True,
    )


def test_beat_options_reach_the_sampler(tmp_path, dancelm_cli, beat_model):
    track = sa.drums(172.0, 0.3, seconds=6.0, rate=16000)  # 172: halved to 86
    wav = tmp_path / "song.wav"
    sa.write_wav(str(wav), track.samples, track.rate)
    beats = tmp_path / "song.beats.txt"
    beats.write_text("".join(f"{t:.4f}\n" for t in track.beats))
    model = dn.Model.load(str(beat_model))
    fps = json.loads(model.tokenizer.spec_json())["fps"]
    # What each option asks for, as Model.generate's beats: the CLI folds a tempo into the
    # model's range as the add-on does (native fold_tempo, beats_for_model).
    audio = dn.read_wav(str(wav))
    tracked = dn.track_beats(audio["samples"], audio["rate"])["beats"]
    runs = {
        "none": ((), {}),
        "bpm": (("--bpm", "118", "--first-beat", "2.5"), {"bpm": 118.0, "first_beat": 2.5}),
        "folded bpm": (("--bpm", "236"), {"bpm": 118.0}),
        "audio": (
            ("--audio", str(wav)),
            {"beat_frames": np.asarray(dn.beats_for_model(tracked)["beats"]) * fps},
        ),
        "beats": (
            ("--beats", str(beats)),
            {
                "beat_frames": np.asarray(
                    dn.beats_for_model(dn.read_beat_times(str(beats)))["beats"]
                )
                * fps
            },
        ),
    }
    motion = {}
    for name, (options, beat_kwargs) in runs.items():
        out = tmp_path / f"{name}.bvh"
        done = generate(dancelm_cli, beat_model, out, *options)
        assert done.returncode == 0, done.stderr
        motion[name] = np.asarray(dn.read_bvh(str(out)).rotations)
        # One path: the same dance as the Python binding asked for the same beats.
        (clip,) = model.generate(FRAMES, seed=SEED, **beat_kwargs)
        written = tmp_path / f"{name}.binding.bvh"
        dn.write_bvh(clip, str(written))
        assert np.array_equal(motion[name], np.asarray(dn.read_bvh(str(written)).rotations)), name
    # The beats change what is sampled, whichever way they are given.
    for name in ("bpm", "audio", "beats"):
        assert not np.allclose(motion["none"], motion[name]), name


def test_beat_frames_count_from_the_prompts_first_frame(tmp_path, dancelm_cli, beat_model):
    model = dn.Model.load(str(beat_model))
    (prompt,) = model.generate(10, seed=1)
    prompt_file = tmp_path / "prompt.bvh"
    dn.write_bvh(prompt, str(prompt_file))
    prompt = dn.read_bvh(str(prompt_file))
    moved = {}
    for first_beat in ("2.5", "12.5"):
        out = tmp_path / f"{first_beat}.bvh"
        done = generate(
            dancelm_cli,
            beat_model,
            out,
            "--prompt",
            str(prompt_file),
            "--bpm",
            "118",
            "--first-beat",
            first_beat,
        )
        assert done.returncode == 0, done.stderr
        moved[first_beat] = np.asarray(dn.read_bvh(str(out)).rotations)
        (clip,) = model.generate(
            FRAMES, prompt=prompt, seed=SEED, bpm=118.0, first_beat=float(first_beat)
        )
        written = tmp_path / f"{first_beat}.binding.bvh"
        dn.write_bvh(clip, str(written))
        assert np.array_equal(moved[first_beat], np.asarray(dn.read_bvh(str(written)).rotations))
    # A beat on the prompt's third frame and one ten frames later (on its last, when the
    # generated frames begin) are different grids for the generated frames.
    assert not np.allclose(moved["2.5"], moved["12.5"])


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
