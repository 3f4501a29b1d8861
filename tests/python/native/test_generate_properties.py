"""Random settings survive Model.generate (property-based, hypothesis): over random tiny
models of both architectures, prompts of any length (none included), any subset of
controlled joints, frames, variations, temperature from 0 to large, top-k and top-p at
their edges, known and unknown conditions, seeds, thread counts and a cancel at a random
frame, every run either succeeds, with one finite clip per variation of the asked length
and the same tokens when repeated on another thread count, or raises the documented error
(ValueError naming the setting, Cancelled when cancelled). The native harness
tests/fuzz/fuzz_generate.cpp does the same under the sanitizers, with random weights too."""

import math
import re

import numpy as np
import pytest
from frame_model_testing import write_spread_frame_model
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from model_testing import spec_json, write_spread_model

import dancelm_native as dn

# One setting at a time made invalid, with the error that must name it (generate.h,
# sampler.h, the conditions' and the control clip's checks).
BROKEN = [
    ("frames", 0, "frames must be at least 1"),
    ("frames", -3, "frames must be at least 1"),
    ("variations", 0, "variations must be between 1 and 64"),
    ("variations", 65, "variations must be between 1 and 64"),
    ("temperature", -0.1, "temperature must be"),
    ("temperature", math.nan, "temperature must be"),
    ("temperature", math.inf, "temperature must be"),
    ("top_k", -1, "top_k must be"),
    ("top_p", 0.0, "top_p must be"),
    ("top_p", 1.0000001, "top_p must be"),
    ("top_p", math.nan, "top_p must be"),
    ("conditions", {"genre": "polka"}, "unknown genre 'polka'"),
    ("conditions", {"weather": "rain"}, "unknown conditioning group 'weather'"),
    ("control", ["left_wing"], "left_wing"),
    ("control_frames", 1, "the control clip has"),
]

MODELS = [
    ("frame-tiny", {}),
    ("frame-tiny", {"softmax": True, "mixtures": 0, "linear_frames": 0, "block_frames": 6}),
    ("frame-tiny", {"mixtures": 3, "softmax": True, "linear_frames": 2, "block_frames": 9}),
    ("tiny", {"block_size": 140}),
]


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("properties")
    spec = spec_json({"genre": ["salsa"], "dancer": ["alice"]})
    out = []
    for i, (config, overrides) in enumerate(MODELS):
        path = folder / f"m{i}.safetensors"
        write = write_spread_frame_model if config.startswith("frame") else write_spread_model
        write(path, config, i, spec, **overrides)
        out.append(dn.Model.load(str(path)))
    return out


def random_clip(frames: int, seed: int, fps: float = 30.0):
    rng = np.random.default_rng(seed)
    rot = rng.uniform(-1.2, 1.2, (frames, 24, 3))
    trans = np.cumsum(rng.uniform(-0.02, 0.02, (frames, 3)), axis=0) + [0.0, 0.9, 0.0]
    return dn.Clip(fps, trans, rot)


JOINTS = ["root", "left_knee", "right_elbow", "spine3"]

requests = st.fixed_dictionaries(
    {
        "model": st.integers(0, len(MODELS) - 1),
        "frames": st.integers(1, 30),
        "variations": st.integers(1, 4),
        "prompt": st.one_of(st.none(), st.integers(0, 40)),
        "prompt_fps": st.sampled_from([30.0, 30.0, 24.0, 60.0]),
        "control": st.lists(st.sampled_from(JOINTS), max_size=3, unique=True),
        "control_extra": st.integers(0, 5),
        "conditions": st.sampled_from([None, {}, {"genre": "salsa"}, {"dancer": "alice"}]),
        "seed": st.integers(0, 2**64 - 1),
        "temperature": st.sampled_from([0.0, 1e-300, 1e-12, 0.5, 1.0, 3.0, 1e6]),
        "top_k": st.sampled_from([0, 1, 2, 5, 255, 256, 300]),
        "top_p": st.sampled_from([1.0, 0.999, 0.5, 1e-9]),
        "keep_frames": st.sampled_from([0, 1, 3, 1000, -1]),
        "threads": st.sampled_from([0, 1, 2]),
        "cancel_at": st.one_of(st.none(), st.none(), st.integers(0, 30)),
        # At most one setting made invalid (a quarter of the draws).
        "broken": st.one_of(st.none(), st.none(), st.none(), st.sampled_from(BROKEN)),
    }
)


def run(model, r, threads=None, cancel_at=None):
    if r["broken"] is not None:
        field, value, _ = r["broken"]
        r = dict(r, **{field: value})
        if field == "control_frames":  # a control clip shorter than the range it controls
            r.update(control=r["control"] or ["left_knee"], frames=max(r["frames"], 2))
    prompt = None
    if r["prompt"] is not None:
        prompt = random_clip(r["prompt"], r["seed"] % 1000, r["prompt_fps"])
    control = None
    if r["control"]:
        # The control clip covers the prompt and the generated frames at the model's 30 fps,
        # in its own fps (that of the prompt), with control_extra frames to spare.
        fps, P = r["prompt_fps"], r["prompt"] or 0
        need = (math.floor((P - 1) * 30.0 / fps + 1e-9) + 1 if P else 0) + max(r["frames"], 0)
        own = math.ceil((need - 1) * fps / 30.0) + 2 + r["control_extra"]
        control = random_clip(r.get("control_frames", own), 7, r["prompt_fps"])

    def progress(done, total):  # False cancels: once `cancel_at` frames are done
        return cancel_at is None or cancel_at < 1 or done < cancel_at

    return model.generate(
        r["frames"],
        conditions=r["conditions"],
        prompt=prompt,
        control=control,
        control_joints=r["control"],
        seed=r["seed"],
        variations=r["variations"],
        temperature=r["temperature"],
        top_k=r["top_k"],
        top_p=r["top_p"],
        keep_frames=r["keep_frames"],
        threads=r["threads"] if threads is None else threads,
        progress=progress,
        return_tokens=True,
    )


@settings(
    max_examples=40,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(r=requests)
def test_random_settings_succeed_or_raise_the_documented_error(models, r):
    model = models[r["model"]]
    if r["broken"] is not None:
        with pytest.raises(ValueError, match=re.escape(r["broken"][2])):
            run(model, r, cancel_at=r["cancel_at"])
        return
    cancels = r["cancel_at"] is not None and 1 <= r["cancel_at"] <= r["frames"]
    if cancels:
        with pytest.raises(dn.Cancelled):
            run(model, r, cancel_at=r["cancel_at"])
        return
    clips, tokens = run(model, r, cancel_at=r["cancel_at"])
    assert len(clips) == len(tokens) == r["variations"]
    for clip in clips:
        assert clip.frames == r["frames"]
        assert np.isfinite(np.asarray(clip.rotations)).all()
        assert np.isfinite(np.asarray(clip.trans)).all()
    # Deterministic: the same request on another thread count gives the same tokens.
    _, again = run(model, r, threads=1 if r["threads"] != 1 else 2)
    for a, b in zip(tokens, again):
        assert np.array_equal(a, b)
