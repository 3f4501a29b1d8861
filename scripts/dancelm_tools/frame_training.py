"""Training windows and scoring for the frame-level model (frame_model.py).

- `FrameSampler`: random training windows of `block_frames` frames from a corpus split, as
  (prefix ids, frame bins, valid frames, channel orders, beat features): the same layout
  the native sampler's window holds, with conditioning dropout (per group, and all groups
  and the beats at once in a share of the windows, as classifier-free guidance needs), a
  share of the windows with beats trained as "no beat", and random controlled-first
  orders.
- `frame_sliding_bits`: bits of every channel of every frame in the native scorer's
  windows (docs/FORMAT.md, "Windows longer than the window", with one temporal position per
  frame; read through dancelm_native.ContextWindow), so it matches `dancelm score`.
- `frame_block_bits`: consecutive non-overlapping windows, cheaper, for validation during
  training.

Names to import: FrameSampler, joint_groups, frame_sliding_bits, frame_block_bits.
"""

from __future__ import annotations

import numpy as np
import torch

import dancelm_native
from dancelm_tools.frame_model import FrameLM, beat_features, random_orders

# Shares of the finetuning windows: all conditions and the beats dropped at once (the
# unconditioned model guidance mixes with; per-group dropout alone would leave 0.25^4 =
# 0.4% of windows), and windows with beats trained as "no beat" (so that "no beat" does not
# simply mean "a take without music").
ALL_DROPOUT = 0.15
BEAT_DROPOUT = 0.2


def joint_groups(tokenizer) -> list[list[int]]:
    """Channels of each controllable unit: the root channels (if any), then each joint."""
    groups = []
    names = tokenizer.channel_names
    root = [i for i, n in enumerate(names) if n.startswith("root.")]  # not the contacts
    if root:
        groups.append(root)
    for j in tokenizer.joints:
        groups.append(list(tokenizer.joint_channels(j)))
    return groups


class FrameSampler:
    """Random windows of whole frames from a corpus split."""

    def __init__(
        self,
        corpus,
        clips: list[dict],
        block_frames: int,
        seed: int,
        p_canonical: float = 0.5,
        all_dropout: float = ALL_DROPOUT,
        beat_dropout: float = BEAT_DROPOUT,
    ):
        from dancelm_tools.corpus import DataError

        if not clips:
            raise DataError(f"{corpus.folder}: no clips to train on")
        self.corpus, self.clips = corpus, clips
        tok = corpus.tokenizer
        self.P, self.C = tok.prefix_length, tok.channels
        self.frames = block_frames
        self.none_prefix = np.asarray(tok.prefix({}), dtype=np.int64)
        self.groups = joint_groups(tok)
        self.p_canonical = p_canonical
        self.all_dropout, self.beat_dropout = all_dropout, beat_dropout
        n = np.array([c["frames"] for c in clips], dtype=np.float64)
        self.weights = n / n.sum()
        self.rng = np.random.default_rng(seed)
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _clip(self, i: int):
        if i not in self._cache:
            clip = self.clips[i]
            seq = self.corpus.sequence(clip)
            self._cache[i] = (
                seq[: self.P].copy(),
                self.corpus.frame_bins(clip).astype(np.int64),
                self.corpus.beats(clip),
            )
        return self._cache[i]

    def batch(self, size: int, conditioned: bool, cond_dropout: float):
        """(prefix, bins, valid, orders, beats) tensors of `size` windows. Beats are dropped
        ("no beat") with probability beat_dropout. Unconditioned (pretraining): every
        condition `none`. Conditioned: each group dropped to `none` with probability
        cond_dropout, and with probability all_dropout every group and the beats at once."""
        F, C, P = self.frames, self.C, self.P
        prefix = np.zeros((size, P), dtype=np.int64)
        bins = np.zeros((size, F, C), dtype=np.int64)
        valid = np.zeros((size, F), dtype=bool)
        beats = np.zeros((size, F, 2), dtype=np.float32)
        for b in range(size):
            i = int(self.rng.choice(len(self.clips), p=self.weights))
            pre, fb, fbeats = self._clip(i)
            start = int(self.rng.integers(0, max(1, len(fb) - F + 1)))
            piece = fb[start : start + F]
            bins[b, : len(piece)] = piece
            valid[b, : len(piece)] = True
            beats[b, : len(piece)] = fbeats[start : start + F]
            drop_beats = self.rng.random() < self.beat_dropout
            if not conditioned:
                prefix[b] = self.none_prefix
            else:
                prefix[b] = pre
                drop = self.rng.random(P - 1) < cond_dropout
                if self.rng.random() < self.all_dropout:
                    drop[:] = True
                    drop_beats = True
                prefix[b, 1:][drop] = self.none_prefix[1:][drop]
            if drop_beats:
                beats[b] = 0.0
        orders = random_orders(size, self.groups, C, self.rng, self.p_canonical)
        return (
            torch.from_numpy(prefix),
            torch.from_numpy(bins),
            torch.from_numpy(valid),
            torch.from_numpy(orders),
            beat_features(beats[..., 0], beats[..., 1]),
        )


def _split_sequence(seq: np.ndarray, P: int, C: int):
    tpf = C + 1
    frames = (len(seq) - P) // tpf
    bins = seq[P : P + frames * tpf].reshape(frames, tpf)[:, :C]
    return np.asarray(seq[:P], dtype=np.int64), np.asarray(bins, dtype=np.int64)


@torch.no_grad()
def _window_bits(
    model: FrameLM,
    prefix: np.ndarray,
    windows: list[np.ndarray],
    order,
    batch: int,
    beat_windows: list[np.ndarray] | None = None,
) -> list[np.ndarray]:
    out = []
    C = model.config.channels
    for s in range(0, len(windows), batch):
        group = windows[s : s + batch]
        width = max(len(w) for w in group)
        x = np.zeros((len(group), width, C), dtype=np.int64)
        beats = np.zeros((len(group), width, 2), dtype=np.float32)
        for i, w in enumerate(group):
            x[i, : len(w)] = w
            if beat_windows is not None:
                beats[i, : len(w)] = beat_windows[s + i]
        pre = torch.from_numpy(np.tile(prefix, (len(group), 1)))
        o = None if order is None else torch.as_tensor(order).expand(len(group), C)
        feats = beat_features(beats[..., 0], beats[..., 1])
        bits = model.channel_bits(pre, torch.from_numpy(x), o, beats=feats).numpy()
        out += [bits[i, : len(w)] for i, w in enumerate(group)]
    return out


def frame_sliding_bits(
    model: FrameLM,
    seq: np.ndarray,
    prefix_length: int,
    channels: int,
    keep: int = 0,
    order=None,
    batch: int = 4,
    beats: np.ndarray | None = None,
) -> np.ndarray:
    """(frames, channels) bits of a token sequence, native sliding-window rule; beats
    (frames, 2) the frames' (bpm, phase) (None: no beat)."""
    prefix, bins = _split_sequence(seq, prefix_length, channels)
    frames = len(bins)
    # (first frame held, k, kend): frames k..kend are predicted by the window of frames
    # first..kend, as the native ContextWindow slides over one temporal position a frame.
    positions = prefix_length + model.config.block_frames
    spans = dancelm_native.ContextWindow(positions, prefix_length, 1, keep).windows(frames)
    windows = [bins[first : kend + 1] for first, _, kend in spans]
    beat_windows = None if beats is None else [beats[first : kend + 1] for first, _, kend in spans]
    out = np.zeros((frames, channels))
    all_bits = _window_bits(model, prefix, windows, order, batch, beat_windows)
    for (first, k, kend), bits in zip(spans, all_bits):
        out[k : kend + 1] = bits[k - first :]
    return out


def frame_block_bits(
    model: FrameLM,
    seq: np.ndarray,
    prefix_length: int,
    channels: int,
    max_frames: int | None = None,
    batch: int = 4,
    beats: np.ndarray | None = None,
) -> np.ndarray:
    """(frames, channels) bits with consecutive non-overlapping windows."""
    prefix, bins = _split_sequence(seq, prefix_length, channels)
    if max_frames is not None:
        bins = bins[:max_frames]
        beats = None if beats is None else beats[:max_frames]  # the same frames as the bins
    F = model.config.block_frames
    windows = [bins[a : a + F] for a in range(0, len(bins), F)]
    beat_windows = None if beats is None else [beats[a : a + F] for a in range(0, len(bins), F)]
    bits = _window_bits(model, prefix, windows, None, batch, beat_windows)
    return np.concatenate(bits) if bits else np.zeros((0, channels))
