"""The frame-level sampler's batched, threaded steps (the mixture's per-bin log-probabilities,
the draws, the channel locations over the variations; the window's refills in chunks):
results are bit-identical for any thread count and batch, and a long refill reports
progress and takes a cancel between its chunks."""

import math

import numpy as np
import pytest
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json

import dancelm_native as dn

ARMS = ["left_shoulder", "left_elbow"]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("batched") / "frame-tiny.safetensors"
    write_spread_frame_model(path, "frame-tiny", 9, spec_json(), block_frames=20)
    return dn.Model.load(str(path))


def test_tokens_do_not_depend_on_threads_or_batch(model):
    keys = model.generate(70, seed=3)[0]
    prompt = keys.slice(0, 12)
    kwargs = dict(prompt=prompt, control=keys, control_joints=ARMS, seed=21, return_tokens=True)
    # 58 frames after a 12-frame prompt in a 20-frame window: several slides and refills.
    runs = {t: model.generate(58, variations=16, threads=t, **kwargs)[1] for t in (1, 2, 3)}
    for t in (2, 3):
        for a, b in zip(runs[1], runs[t]):
            assert np.array_equal(a, b), f"threads {t}"
    # A variation's tokens are its own: the same when generated alone.
    alone = model.generate(58, variations=1, threads=2, **kwargs)[1][0]
    assert np.array_equal(alone, runs[1][0])
    assert not np.array_equal(runs[1][0], runs[1][1])


def test_a_long_refill_reports_progress_and_takes_a_cancel(model):
    prompt = model.generate(19, seed=4)[0]  # fills the window: 19 frames x 64 rows to refill
    calls = []
    model.generate(2, prompt=prompt, variations=64, progress=lambda d, t: calls.append(d))
    # After the prefix and after each chunk of the refill (one forward call of the temporal
    # stack: 3 frames of 64 rows), then after each frame: at least once every 4 frames.
    refill = calls[:-2]
    assert calls[-2:] == [1, 2] and set(refill) == {0}, calls
    assert len(refill) >= math.ceil(19 / 4), calls

    def stop_at_third(done, total):
        calls.append(done)
        return len(calls) < 3

    calls.clear()
    with pytest.raises(dn.Cancelled):
        model.generate(2, prompt=prompt, variations=64, progress=stop_at_third)
    assert calls == [0, 0, 0]  # cancelled between the refill's chunks, before any frame
