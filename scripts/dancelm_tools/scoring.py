"""Bits per frame of token sequences under the PyTorch model (model.py).

Two ways to cut a long sequence into windows:
- `sliding_token_bits`: exactly the native scorer's windows (native/core/generate/
  context_window.h, read through dancelm_native.ContextWindow): frame k is predicted, all
  its tokens, with one window holding BOS + conditions and the newest whole frames; when
  frame k's last token would need more than block_size inputs the window slides to keep the
  newest `keep` whole frames. So this matches `dancelm score` and measures the contexts
  sampling uses. Used by evaluation and the exported figure.
- `block_token_bits`: consecutive non-overlapping windows (each frame sees only the frames
  of its own window). Several times cheaper; used for periodic validation during training.

Both score every token after the conditioning prefix (each frame's channels and its
separator) with the full softmax, in bits. Names to import: sliding_token_bits,
block_token_bits, with_conditions, per_channel_bits, bits_report, sequence_token_bits.

The frame-level model (frame_model.py) is scored by `sequence_token_bits` through
frame_training's frame-window versions of the same two rules; it pays nothing for
separators (they are implied), so their slot holds zeros.
"""

from __future__ import annotations

import math

import numpy as np
import torch

import dancelm_native

LOG2E = 1.0 / math.log(2.0)


def with_conditions(seq: np.ndarray, prefix_ids: np.ndarray) -> np.ndarray:
    """The sequence with its prefix (BOS + conditions) replaced."""
    out = np.array(seq, dtype=np.int64, copy=True)
    out[: len(prefix_ids)] = prefix_ids
    return out


@torch.no_grad()
def _bits_of_windows(model, windows: list[np.ndarray], device, batch: int) -> list[np.ndarray]:
    """-log2 p(window[i+1] | window[:i+1]) for each window, as arrays of len(window)-1."""
    out = []
    for s in range(0, len(windows), batch):
        group = windows[s : s + batch]
        width = max(len(w) for w in group)
        x = np.zeros((len(group), width), dtype=np.int64)
        for i, w in enumerate(group):
            x[i, : len(w)] = w
        xt = torch.from_numpy(x).to(device)
        logp = model(xt[:, :-1]).float().log_softmax(dim=-1)
        nll = -logp.gather(-1, xt[:, 1:, None]).squeeze(-1) * LOG2E
        nll = nll.cpu().numpy()
        out += [nll[i, : len(w) - 1] for i, w in enumerate(group)]
    return out


def sliding_token_bits(
    model, seq: np.ndarray, prefix: int, tpf: int, device="cpu", keep: int = 0, batch: int = 8
) -> np.ndarray:
    """Bits of every token after the prefix (frames * tpf), native sliding-window rule."""
    frames = (len(seq) - prefix) // tpf
    # (first frame held, k, kend): frames k..kend are predicted by the window of frames
    # first..kend, as the native ContextWindow slides.
    window = dancelm_native.ContextWindow(model.config.block_size, prefix, tpf, keep)
    spans = window.windows(frames)
    windows = [
        np.concatenate([seq[:prefix], seq[prefix + first * tpf : prefix + (kend + 1) * tpf]])
        for first, _, kend in spans
    ]
    bits = np.zeros(frames * tpf)
    for (first, k, kend), nll in zip(spans, _bits_of_windows(model, windows, device, batch)):
        # Window position p holds seq[prefix + first*tpf + (p - prefix)]; nll[p-1] is its bits.
        lo = prefix + (k - first) * tpf
        hi = prefix + (kend + 1 - first) * tpf
        bits[k * tpf : (kend + 1) * tpf] = nll[lo - 1 : hi - 1]
    return bits


def block_token_bits(
    model,
    seq: np.ndarray,
    prefix: int,
    tpf: int,
    device="cpu",
    batch: int = 8,
    max_frames: int | None = None,
) -> np.ndarray:
    """Bits of every token after the prefix, with consecutive non-overlapping windows."""
    block = model.config.block_size
    frames = (len(seq) - prefix) // tpf
    if max_frames is not None:
        frames = min(frames, max_frames)
    per = (block + 1 - prefix) // tpf  # whole frames whose tokens fit as targets
    if per < 1:
        raise ValueError(f"a window of {block} tokens cannot hold the prefix and one frame")
    windows = [
        np.concatenate([seq[:prefix], seq[prefix + a * tpf : prefix + min(frames, a + per) * tpf]])
        for a in range(0, frames, per)
    ]
    nll = _bits_of_windows(model, windows, device, batch)
    return np.concatenate([n[prefix - 1 :] for n in nll]) if nll else np.zeros(0)


def per_channel_bits(token_bits: np.ndarray, tpf: int) -> np.ndarray:
    """Total bits of each slot of the frame (channels..., separator) over all frames."""
    frames = len(token_bits) // tpf
    return token_bits[: frames * tpf].reshape(frames, tpf).sum(axis=0)


def bits_report(tokenizer, channel_totals: np.ndarray, frames: int) -> dict:
    """bits/frame total, per joint ('root' for the root channels, 'contact' for the contact
    channels) and of the separator, from per-slot totals (as per_channel_bits sums them)
    over `frames` frames; with contact channels also the bits/frame of the other slots."""
    names = tokenizer.channel_names
    per_joint: dict[str, float] = {}
    for c, name in enumerate(names):
        joint = name.rsplit(".", 1)[0]  # root.height -> root, contact.left_foot -> contact
        per_joint[joint] = per_joint.get(joint, 0.0) + channel_totals[c] / frames
    report = {
        "frames": int(frames),
        "bits_per_frame": float(channel_totals.sum() / frames),
        "per_joint_bits_per_frame": {k: float(v) for k, v in per_joint.items()},
        "separator_bits_per_frame": float(channel_totals[len(names)] / frames),
    }
    if "contact" in per_joint:
        report["bits_per_frame_without_contact"] = report["bits_per_frame"] - per_joint["contact"]
    return report


def sequence_token_bits(
    model,
    seq: np.ndarray,
    prefix: int,
    tpf: int,
    device="cpu",
    sliding: bool = True,
    max_frames: int | None = None,
    beats: np.ndarray | None = None,
) -> np.ndarray:
    """Bits of every token after the prefix (frames * tpf, separators included) under
    either architecture: the flat GPT or the frame-level model (beats: the frames' (bpm,
    phase), frame-level models only; None: no beat)."""
    from dancelm_tools.frame_model import FrameLM

    if isinstance(model, FrameLM):
        from dancelm_tools.frame_training import frame_block_bits, frame_sliding_bits

        channels = tpf - 1
        if sliding:
            bits = frame_sliding_bits(model, seq, prefix, channels, beats=beats)
            if max_frames is not None:
                bits = bits[:max_frames]
        else:
            bits = frame_block_bits(
                model, seq, prefix, channels, max_frames=max_frames, beats=beats
            )
        return np.concatenate([bits, np.zeros((len(bits), 1))], axis=1).reshape(-1)
    if sliding:
        bits = sliding_token_bits(model, seq, prefix, tpf, device)
        return bits if max_frames is None else bits[: max_frames * tpf]
    return block_token_bits(model, seq, prefix, tpf, device, max_frames=max_frames)
