"""Generation with the native sampler: determinism, grammar, controlled joints, long dances
with a sliding window, conditioning, cancellation and the GIL. Every test runs on both
architectures (the flat GPT and the frame-level model): the surface is the same."""

import threading
import time

import numpy as np
import pytest
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json, write_spread_model

import dancelm_native as dn

# Joints whose decoded axis-angle re-encodes to the same bins even for the random poses of
# an untrained model (no folded joints above them; root and pelvis channels are integrated
# or have the heading removed, which random tilts of up to 180 degrees do not survive).
PLAIN_JOINTS = [
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "neck",
    "left_elbow",
    "right_elbow",
]

CONDITIONS = {"dancer": ["alice", "bob"], "genre": ["salsa"], "music": [], "source": ["cmu"]}


@pytest.fixture(scope="module", params=["tiny", "frame-tiny"])
def model(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("sampler") / f"{request.param}.safetensors"
    if request.param.startswith("frame"):
        write_spread_frame_model(path, request.param, 7, spec_json(CONDITIONS))
    else:
        write_spread_model(path, request.param, 7, spec_json(CONDITIONS))
    return dn.Model.load(str(path))


@pytest.fixture(scope="module")
def dance(model):
    """A 40-frame dance sampled from the model itself, used as prompt and control keys."""
    return model.generate(40, seed=123)[0]


def frames_of(model, ids):
    tpf = model.tokenizer.tokens_per_frame
    assert len(ids) % tpf == 0
    return np.asarray(ids).reshape(-1, tpf)


def test_same_seed_same_output_and_different_seeds_differ(model):
    a = model.generate(12, seed=5, variations=2, temperature=0.9, top_k=50, top_p=0.95)
    b = model.generate(12, seed=5, variations=2, temperature=0.9, top_k=50, top_p=0.95)
    c = model.generate(12, seed=6, variations=2, temperature=0.9, top_k=50, top_p=0.95)
    for x, y in zip(a, b):
        assert np.array_equal(x.rotations, y.rotations) and np.array_equal(x.trans, y.trans)
    assert not np.array_equal(a[0].rotations, c[0].rotations)
    assert not np.array_equal(a[0].rotations, a[1].rotations)  # variations differ


def test_variation_streams_do_not_depend_on_the_batch(model):
    one = model.generate(8, seed=9, variations=1, return_tokens=True)[1][0]
    three = model.generate(8, seed=9, variations=3, return_tokens=True)[1]
    assert np.array_equal(one, three[0])


def test_every_frame_has_the_channels_then_a_separator(model):
    tok = model.tokenizer
    clips, tokens = model.generate(20, seed=1, variations=3, return_tokens=True)
    for clip, ids in zip(clips, tokens):
        assert clip.frames == 20 and clip.fps == tok.fps
        frames = frames_of(model, ids)
        assert frames.shape == (20, tok.channels + 1)
        assert np.all(frames[:, :-1] < tok.bins) and np.all(frames[:, :-1] >= 0)
        assert np.all(frames[:, -1] == tok.sep_id)
        plain = [c for j in PLAIN_JOINTS for c in tok.joint_channels(j)]
        decoded = tok.encode_frames(clip).reshape(20, -1)
        assert np.array_equal(decoded[:, plain], frames[:, plain])


def test_greedy_is_top_k_one(model):
    greedy = model.generate(6, seed=1, temperature=0, return_tokens=True)[1][0]
    top1 = model.generate(6, seed=2, top_k=1, return_tokens=True)[1][0]
    assert np.array_equal(greedy, top1)


def test_controlled_channels_are_the_keys_over_the_whole_range(model, dance):
    tok = model.tokenizer
    prompt = dance.slice(0, 10)
    joints = ["left_knee", "right_elbow", "root"]
    clips, tokens = model.generate(
        30,
        prompt=prompt,
        control=dance,
        control_joints=joints,
        seed=4,
        variations=2,
        return_tokens=True,
    )
    keys = tok.encode_frames(dance).reshape(dance.frames, -1)[10:40]
    channels = [c for j in joints[:2] for c in tok.joint_channels(j)] + [0, 1, 2, 3]
    for clip, ids in zip(clips, tokens):
        frames = frames_of(model, ids)
        assert np.array_equal(frames[:, channels], keys[:, channels])
        # ... and the clip decodes to exactly those bins (joints: see PLAIN_JOINTS).
        decoded = tok.encode_frames(clip).reshape(30, -1)
        assert np.array_equal(decoded[:, channels[:6]], keys[:, channels[:6]])
    # Uncontrolled channels are sampled, so the variations differ there.
    free = [c for c in range(tok.channels) if c not in channels]
    assert not np.array_equal(
        frames_of(model, tokens[0])[:, free], frames_of(model, tokens[1])[:, free]
    )


def test_control_errors_name_the_problem(model, dance):
    with pytest.raises(ValueError, match="control clip has 40 frames"):
        model.generate(50, control=dance, control_joints=["neck"])
    with pytest.raises(ValueError, match="left_wrist"):
        model.generate(5, control=dance, control_joints=["left_wrist"])
    with pytest.raises(ValueError, match="control clip"):
        model.generate(5, control_joints=["neck"])


def test_600_frames_with_a_window_of_a_few_frames(model):
    assert model.window_frames < 100
    clips, tokens = model.generate(600, seed=3, return_tokens=True)
    assert clips[0].frames == 600
    frames = frames_of(model, tokens[0])
    assert frames.shape[0] == 600 and np.all(frames[:, -1] == model.tokenizer.sep_id)
    assert np.isfinite(clips[0].trans).all() and np.isfinite(clips[0].rotations).all()


def test_long_prompt_slides_the_window(model, dance):
    assert dance.frames > model.window_frames
    a = model.generate(5, prompt=dance, seed=2, return_tokens=True)[1][0]
    # Only the newest frames are seen: a prompt with different early frames gives the same.
    other = dn.concatenate([model.generate(10, seed=77)[0], dance.slice(10, 40)])
    b = model.generate(5, prompt=other, seed=2, return_tokens=True)[1][0]
    assert np.array_equal(a, b)


def test_conditioning_prefix_changes_the_dance_and_unknown_names_list_valid_ones(model):
    a = model.generate(5, conditions={"dancer": "alice"}, seed=1, return_tokens=True)[1][0]
    b = model.generate(5, conditions={"dancer": "bob"}, seed=1, return_tokens=True)[1][0]
    assert not np.array_equal(a, b)
    with pytest.raises(ValueError, match=r"carol.*alice.*bob"):
        model.generate(5, conditions={"dancer": "carol"})


def test_bad_sampling_parameters_are_errors(model):
    for kwargs, word in [
        ({"temperature": -1}, "temperature"),
        ({"top_p": 0}, "top_p"),
        ({"top_k": -2}, "top_k"),
        ({"variations": 0}, "variations"),
        ({"frames": 0}, "frames"),
    ]:
        args = {"frames": 3, **kwargs}
        with pytest.raises(ValueError, match=word):
            model.generate(**args)


def test_progress_reports_every_frame(model):
    seen = []
    model.generate(7, progress=lambda done, total: seen.append((done, total)))
    assert seen == [(i, 7) for i in range(1, 8)]


def test_cancel_from_another_thread_returns_promptly_without_result(model):
    token = dn.CancelToken()
    outcome = {}
    reached = threading.Event()

    def progress(done, total):
        if done >= 20:
            reached.set()

    def run():
        try:
            outcome["result"] = model.generate(100000, progress=progress, cancel=token)
        except dn.Cancelled as e:
            outcome["cancelled"] = e

    worker = threading.Thread(target=run)
    worker.start()
    assert reached.wait(30)
    t0 = time.perf_counter()
    token.cancel()
    worker.join(5)
    assert not worker.is_alive()
    assert time.perf_counter() - t0 < 1.0
    assert "cancelled" in outcome and "result" not in outcome


def test_progress_returning_false_cancels(model):
    with pytest.raises(dn.Cancelled):
        model.generate(1000, progress=lambda done, total: done < 3)


def test_the_gil_is_released_while_generating(model):
    ticks = 0
    worker = threading.Thread(target=lambda: model.generate(300, seed=1))
    worker.start()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert ticks > 20  # the main thread kept running


def test_the_bound_sampler_draws_as_generate_does(tmp_path):
    """dancelm_native.Sampler, the native chain for token loops written in Python (the
    PyTorch reference decoding), fed the native decoder's logits token by token, draws each
    variation's tokens exactly as Model.generate does."""
    path = tmp_path / "tiny.safetensors"
    write_spread_model(path, "tiny", 3, spec_json(CONDITIONS))
    model = dn.Model.load(str(path))
    tok = model.tokenizer
    frames = (model.block_size - tok.prefix_length) // tok.tokens_per_frame - 1  # one window
    settings = dict(temperature=0.9, top_k=40, top_p=0.95)
    _, expected = model.generate(frames, seed=8, variations=2, return_tokens=True, **settings)
    for v in range(2):
        sampler = dn.Sampler(8, v, **settings)
        decoder = model.decoder(1)
        logits = decoder.feed(np.asarray([tok.prefix({})], dtype=np.int32))[0, -1]
        drawn = []
        for _ in range(frames):
            for _ in range(tok.channels):
                drawn.append(sampler.sample(logits, 0, tok.bins))
                logits = decoder.feed(np.asarray([[drawn[-1]]], dtype=np.int32))[0, -1]
            drawn.append(tok.sep_id)
            logits = decoder.feed(np.asarray([[tok.sep_id]], dtype=np.int32))[0, -1]
        assert drawn == list(expected[v]), v
    with pytest.raises(ValueError, match="top_p"):
        dn.Sampler(top_p=0)
    with pytest.raises(ValueError, match="allowed ids"):
        dn.Sampler().sample(np.zeros(4, dtype=np.float32), 2, 9)
