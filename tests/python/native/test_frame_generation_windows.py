"""Generation across window slides, for a frame model with every format-3 input (conditions
on every frame, beat inputs, a contact head): greedy sampling picks, at every generated
frame before and after each slide, the most likely bin of the PyTorch reference run on the
window the native sliding-window rule gives that frame, teacher-forced on the generated
bins. A refill after a slide that lost or shifted an input (the prefix, a frame's
conditions, its beat, the linear path's history) would move the choices after it."""

import json

import numpy as np
import pytest
import torch
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json

import dancelm_native as dn
from dancelm_tools.frame_model import beat_features

CONDITIONS = {"genre": ["salsa", "krump"], "dancer": ["ann", "bob"]}
BLOCK_FRAMES = 12


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    spec = json.loads(dn.default_spec_json("floor", True))
    spec["conditions"] = json.loads(spec_json(CONDITIONS))["conditions"]
    path = tmp_path_factory.mktemp("frame-windows") / "frame-tiny-v3.safetensors"
    ref = write_spread_frame_model(
        path,
        "frame-tiny",
        6,
        json.dumps(spec),
        frame_conditions=True,
        beat_inputs=True,
        contact_head=True,
        block_frames=BLOCK_FRAMES,
    )
    return ref.double(), dn.Model.load(str(path))


@pytest.mark.parametrize("keep", [0, 3])
def test_greedy_generation_follows_the_reference_across_slides(pair, keep):
    ref, model = pair
    tok = model.tokenizer
    frames = 50
    conditions = {"genre": "krump", "dancer": "bob"}
    bpm = np.full(frames, 117.0)
    phase = (np.arange(frames) * 117.0 / 60.0 / tok.fps + 0.3) % 1.0
    _, tokens = model.generate(
        frames,
        conditions,
        temperature=0,
        guidance=1.0,
        feet_on_floor=False,
        keep_frames=keep,
        frame_bpm=bpm.tolist(),
        frame_phase=phase.tolist(),
        return_tokens=True,
    )
    bins = np.asarray(tokens[0]).reshape(frames, -1)[:, :-1]
    prefix = torch.as_tensor(np.asarray([tok.prefix(conditions)]))
    feats = beat_features(bpm, phase).numpy()

    rule = dn.ContextWindow(tok.prefix_length + BLOCK_FRAMES, tok.prefix_length, 1, keep)
    checked, near_ties = 0, 0
    windows = rule.windows(frames)  # (first frame, first predicted, last frame)
    for first, k, kend in windows:
        with torch.no_grad():
            lp = ref(
                prefix,
                torch.as_tensor(bins[first : kend + 1])[None],
                all_bins=True,
                beats=torch.as_tensor(feats[first : kend + 1])[None],
            )[0].numpy()
        for f in range(k, kend + 1):
            top2 = np.sort(lp[f - first], axis=-1)[:, -2:]
            clear = top2[:, 1] - top2[:, 0] > 1e-3  # float32 against float64: skip near ties
            near_ties += int((~clear).sum())
            best = lp[f - first].argmax(-1)
            assert np.array_equal(best[clear], bins[f][clear]), f"frame {f} (window {first}..)"
            checked += 1
    slides = len(windows) - 1
    assert checked == frames and slides >= 3
    assert near_ties < frames * tok.channels // 50
