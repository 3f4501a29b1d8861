"""The frame-level dance model (the PyTorch reference network of `architecture: frame`).

The same causal language model over the same tokens as the flat GPT (model.py),
factorised the same way (frame by frame, channel by channel in the frame's order), but
with one temporal step per frame instead of one per token, as in MEGABYTE (patches =
frames), the RQ-Transformer and Moshi's depth transformer:

    temporal transformer   one position per conditioning token of the prefix, then one per
                           frame; the input of frame t is a linear map of its channels' bin
                           embeddings and of their dequantized values, plus a position
                           embedding. Its output at frame t summarises frames <= t.
    channel decoder        a small causal transformer over the channels of frame t+1, in
                           the frame's order: position i sees the temporal output, which
                           channel it predicts, and the bins of the channels before it.
    output distribution    per channel, over the bins: a discretised mixture of logistics
                           (PixelCNN++) over the bin index, and/or the paper's free softmax
                           (both: the free logits are added to the mixture's log-probs).
    linear location path   every mixture component sits at mu_lin + offset: mu_lin is a
                           linear prediction h from the previous `linear_frames` frames'
                           values, plus a linear function of the innovations (value minus
                           h) of the channels already known in this frame, whatever the
                           order (initialised from a ridge fit, or as "the previous value"),
                           so the untrained network starts at a linear predictor and learns
                           what a linear model cannot. Innovations rather than values: a
                           channel whose usual predecessors come later in a controlled-first
                           order still gets an unbiased prediction from the history.

Channel order: canonical (the tokenizer's channel order) unless some joints are controlled;
then their channels come first (canonical among themselves), then the rest, so every
generated channel of a frame sees the animator's keys for that same frame. Training draws
such orders at random (`random_orders`).

Values: channel value u = (bin + 0.5) / bins * 2 - 1 in [-1, 1] (an affine map of the
dequantized value, which the linear maps absorb); locations and scales are in bin-index
units, bin b covering [b, b + 1).

Format version 3 options (docs/FORMAT.md 5.1), each off in older files:
    frame_conditions   an embedding of the four condition values added to every frame's
                       input, so the conditions reach every frame, not only the prefix;
    beat_inputs        the beat of the predicted frame (has beat, sin/cos of its phase, its
                       tempo; `beat_features`) added to the input whose output predicts it;
    contact_head       a Bernoulli head for the contact channels (the tokenizer's
                       contact_channels, channels 0 and 1), whose only bins are 0 and B-1.

The native implementation (native/core/model/frame_model.cpp) computes exactly this network
(parity test to 1e-4). Names to import: FrameConfig, FrameLM, FRAME_CONFIGS,
frame_config_for, canonical_order, controlled_first_order, random_orders,
bin_log_probs, fit_linear_paths.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from dancelm_tools.model import Block, GPTConfig
from dancelm_tools.model_sizes import FRAME_CONFIGS

# Bounds of the log scale of a mixture component (bin units): 0.0067 .. 403 bins.
LOG_SCALE_MIN, LOG_SCALE_MAX = -5.0, 6.0
# The tokenizer's contact channels (contact.left_foot, contact.right_foot), first in a frame.
CONTACT_CHANNELS = 2
# Beat features (docs/FORMAT.md 5.1): has beat, sin and cos of the phase, the tempo mapped
# so that 80..135 BPM (what AIST++ holds) is -1..1.
BEAT_FEATURES = 4
TEMPO_CENTRE, TEMPO_HALF_RANGE = 107.5, 27.5


def beat_features(bpm, phase) -> torch.Tensor:
    """(..., 4) float32 beat features of frames with tempo bpm (0: no beat) and phase in
    [0, 1): (1, sin 2 pi phase, cos 2 pi phase, (bpm - 107.5) / 27.5), or zeros."""
    bpm = torch.as_tensor(bpm, dtype=torch.float64)
    phase = torch.as_tensor(phase, dtype=torch.float64)
    has = (bpm > 0).to(torch.float64)
    angle = 2.0 * math.pi * phase
    out = torch.stack(
        [
            has,
            has * torch.sin(angle),
            has * torch.cos(angle),
            has * (bpm - TEMPO_CENTRE) / TEMPO_HALF_RANGE,
        ],
        dim=-1,
    )
    return out.to(torch.float32)


@dataclass
class FrameConfig:
    architecture: str = "frame"
    vocab_size: int = 300  # the tokenizer's (conditioning tokens are embedded by id)
    channels: int = 43  # the tokenizer's channels per frame
    bins: int = 256  # the tokenizer's bins
    prefix: int = 5  # BOS + conditioning tokens
    block_frames: int = 256  # frames the temporal window holds (after the prefix)
    n_layer: int = 6  # temporal transformer
    n_head: int = 8
    n_embd: int = 256
    bin_embd: int = 16  # width of each channel's bin embedding in the frame input
    dec_layer: int = 2  # channel decoder
    dec_head: int = 4
    dec_embd: int = 128
    mixtures: int = 4  # logistic components per channel (0: none)
    softmax: bool = False  # free logits over the bins (the paper's head)
    linear_frames: int = 4  # previous frames in the linear location path (0: absolute)
    frame_conditions: bool = False  # conditions added to every frame's input
    beat_inputs: bool = False  # the predicted frame's beat as an input
    contact_head: bool = False  # a Bernoulli head for the contact channels
    dropout: float = 0.0  # training only

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "FrameConfig":
        known = {f.name for f in fields(FrameConfig)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown frame model config fields: {sorted(unknown)}")
        return FrameConfig(**d)

    def validate(self) -> None:
        if self.architecture != "frame":
            raise ValueError(f"frame model config: architecture is {self.architecture!r}")
        for name in (
            "vocab_size",
            "channels",
            "bins",
            "prefix",
            "block_frames",
            "n_layer",
            "n_head",
            "n_embd",
            "bin_embd",
            "dec_layer",
            "dec_head",
            "dec_embd",
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
                raise ValueError(f"frame model config: {name} must be a positive integer")
        for name in ("mixtures", "linear_frames"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"frame model config: {name} must be an integer >= 0")
        if self.n_embd % self.n_head:
            raise ValueError("frame model config: n_embd must be divisible by n_head")
        if self.dec_embd % self.dec_head:
            raise ValueError("frame model config: dec_embd must be divisible by dec_head")
        if self.mixtures > 64:
            raise ValueError("frame model config: mixtures must be at most 64")
        if self.mixtures == 0 and not self.softmax:
            raise ValueError("frame model config: needs mixtures > 0 or softmax")
        for name in ("softmax", "frame_conditions", "beat_inputs", "contact_head"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"frame model config: {name} must be true or false")
        if self.contact_head and self.channels < CONTACT_CHANNELS:
            raise ValueError("frame model config: contact_head needs the two contact channels")
        if self.frame_conditions and self.vocab_size <= self.bins + 2:
            raise ValueError("frame model config: frame_conditions needs conditioning tokens")

    def uses_version_3(self) -> bool:
        """Whether the config needs model file format_version 3."""
        return self.frame_conditions or self.beat_inputs or self.contact_head

    def temporal(self) -> GPTConfig:
        return GPTConfig(
            vocab_size=self.vocab_size,
            block_size=self.prefix + self.block_frames,
            n_layer=self.n_layer,
            n_head=self.n_head,
            n_embd=self.n_embd,
            dropout=self.dropout,
        )

    def decoder(self) -> GPTConfig:
        return GPTConfig(
            vocab_size=self.bins,
            block_size=self.channels,
            n_layer=self.dec_layer,
            n_head=self.dec_head,
            n_embd=self.dec_embd,
            dropout=self.dropout,
        )


# The named sizes (the tokenizer sets vocab_size, channels, bins and prefix) are
# model_sizes.FRAME_CONFIGS.


def frame_config_for(
    name: str, vocab_size: int, channels: int, bins: int, prefix: int, **overrides
) -> FrameConfig:
    if name not in FRAME_CONFIGS:
        raise ValueError(f"unknown frame config '{name}', expected one of {sorted(FRAME_CONFIGS)}")
    cfg = FrameConfig(
        vocab_size=vocab_size,
        channels=channels,
        bins=bins,
        prefix=prefix,
        **{**FRAME_CONFIGS[name], **overrides},
    )
    cfg.validate()
    return cfg


# ----------------------------------------------------------------------------- orders


def canonical_order(channels: int) -> list[int]:
    return list(range(channels))


def controlled_first_order(channels: int, controlled: list[int]) -> list[int]:
    """Position -> channel: the controlled channels first (in channel order), then the rest."""
    first = sorted(set(controlled))
    return first + [c for c in range(channels) if c not in set(first)]


def random_orders(
    batch: int,
    groups: list[list[int]],
    channels: int,
    rng: np.random.Generator,
    p_canonical: float = 0.5,
) -> np.ndarray:
    """(batch, channels) orders for training: canonical with probability p_canonical, else a
    random non-empty proper subset of the joint groups (channels of one joint, or the root
    channels) first."""
    out = np.tile(np.arange(channels), (batch, 1))
    for b in range(batch):
        if rng.random() < p_canonical:
            continue
        n = int(rng.integers(1, len(groups)))
        chosen = rng.choice(len(groups), size=n, replace=False)
        out[b] = controlled_first_order(channels, [c for g in chosen for c in groups[g]])
    return out


# ----------------------------------------------------------------------------- distribution


def log_sigmoid(x: torch.Tensor) -> torch.Tensor:
    return torch.minimum(x, torch.zeros_like(x)) - torch.log1p(torch.exp(-x.abs()))


def logistic_bin_log_probs(
    mu: torch.Tensor, log_s: torch.Tensor, b: torch.Tensor, bins: int
) -> torch.Tensor:
    """log P(bin b) of a logistic(mu, e^log_s) discretised over bins [b, b+1), the edge bins
    taking the tails. Broadcasts mu, log_s (..., K) against b (..., K) or (..., 1, ...).
    Uses sigma(a) - sigma(c) = sigma(a) sigma(-c) (1 - e^(c - a)) with a - c = 1/s, so every
    term is a stable log-sigmoid and one constant per component."""
    inv_s = torch.exp(-log_s)
    a = (b + 1.0 - mu) * inv_s  # upper edge
    c = (b - mu) * inv_s  # lower edge
    upper = torch.where(b < bins - 1, log_sigmoid(a), torch.zeros_like(a))
    lower = torch.where(b > 0, log_sigmoid(-c), torch.zeros_like(c))
    width = torch.log(-torch.expm1(-inv_s))
    middle = torch.where((b > 0) & (b < bins - 1), width, torch.zeros_like(width))
    return upper + lower + middle


def bin_log_probs(
    mix: torch.Tensor | None,
    logits: torch.Tensor | None,
    mu_lin: torch.Tensor,
    log_scale: torch.Tensor,
    bins: int,
    targets: torch.Tensor | None = None,
):
    """Per-channel output distribution over the bins.

    mix: (..., 3K) raw head outputs (weight logits, location offsets in base scales, log-scale
    offsets) or None; logits: (..., bins) free logits or None; mu_lin, log_scale: (...) the
    location path and the channel's base log scale. With targets (...): log p(target);
    otherwise (..., bins) log-probabilities of every bin."""
    if mix is not None:
        K = mix.shape[-1] // 3
        w, d, ds = mix[..., :K], mix[..., K : 2 * K], mix[..., 2 * K :]
        base = log_scale[..., None]
        mu = mu_lin[..., None] + torch.exp(base) * d  # (..., K)
        log_s = (base + ds).clamp(LOG_SCALE_MIN, LOG_SCALE_MAX)
        log_w = F.log_softmax(w, dim=-1)
    if logits is None and targets is not None:
        b = targets[..., None].to(mu.dtype)
        return torch.logsumexp(log_w + logistic_bin_log_probs(mu, log_s, b, bins), dim=-1)
    out = 0.0
    if mix is not None:
        b = torch.arange(bins, dtype=mu.dtype, device=mu.device)
        lp = logistic_bin_log_probs(mu[..., None, :], log_s[..., None, :], b[:, None], bins)
        out = torch.logsumexp(log_w[..., None, :] + lp, dim=-1)  # (..., bins)
    if logits is not None:
        out = F.log_softmax(out + logits, dim=-1)
    if targets is not None:
        return out.gather(-1, targets[..., None]).squeeze(-1)
    return out


# ----------------------------------------------------------------------------- network


class FrameLM(nn.Module):
    def __init__(self, config: FrameConfig, contact_channels: int | None = None):
        """contact_channels: how many of the first channels are the tokenizer's contact
        channels (0 or 2; default 2 with contact_head, else 0). Their distribution is over
        bins 0 and bins - 1 only."""
        super().__init__()
        config.validate()
        self.config = c = config
        if contact_channels is None:
            contact_channels = CONTACT_CHANNELS if c.contact_head else 0
        if contact_channels not in (0, CONTACT_CHANNELS) or (
            c.contact_head and contact_channels != CONTACT_CHANNELS
        ):
            raise ValueError(
                f"frame model: contact_channels must be 0 or {CONTACT_CHANNELS} "
                f"({CONTACT_CHANNELS} with contact_head), got {contact_channels}"
            )
        self.contact_channels = contact_channels
        tcfg, dcfg = c.temporal(), c.decoder()
        C, D, d = c.channels, c.n_embd, c.dec_embd
        self.temporal = nn.ModuleDict(
            dict(
                wte=nn.Embedding(c.vocab_size, D),  # prefix tokens
                bin_emb=nn.Embedding(c.bins, c.bin_embd),  # frame input: bins ...
                frame_in=nn.Linear(C * c.bin_embd, D),  # ... of every channel
                value_in=nn.Linear(C, D, bias=False),  # ... and their values
                wpe=nn.Embedding(tcfg.block_size, D),
                drop=nn.Dropout(c.dropout),
                h=nn.ModuleList([Block(tcfg) for _ in range(c.n_layer)]),
                ln_f=nn.LayerNorm(D),
            )
        )
        if c.frame_conditions:  # one row per conditioning token, in vocabulary order
            self.temporal["cond_in"] = nn.Embedding(c.vocab_size - c.bins - 2, D)
        if c.beat_inputs:
            self.temporal["beat_in"] = nn.Linear(BEAT_FEATURES, D, bias=False)
        self.decoder = nn.ModuleDict(
            dict(
                ctx_in=nn.Linear(D, d),  # the temporal output
                query=nn.Embedding(C, d),  # the channel this position predicts
                wpe=nn.Embedding(C, d),  # the position in the frame's order
                loc_in=nn.Embedding(C, d),  # x its linear location (normalised)
                prev_bin=nn.Embedding(c.bins, d),  # the previous position's bin ...
                prev_chan=nn.Embedding(C, d),  # ... its channel ...
                prev_value=nn.Embedding(C, d),  # ... x its value
                h=nn.ModuleList([Block(dcfg) for _ in range(c.dec_layer)]),
                ln_f=nn.LayerNorm(d),
            )
        )
        self.dec_start = nn.Parameter(torch.zeros(d))  # "previous" input of position 0
        if c.mixtures:
            self.head_mix = nn.Linear(d, 3 * c.mixtures)
        if c.softmax:
            self.head_logits = nn.Linear(d, c.bins)
        if c.contact_head:  # row k: contact channel k
            self.head_contact = nn.Linear(d, CONTACT_CHANNELS)
        A = c.linear_frames
        if A:
            self.loc_hist = nn.Parameter(torch.zeros(C, A * C))
            self.loc_intra = nn.Parameter(torch.zeros(C, C))
        self.loc_bias = nn.Parameter(torch.zeros(C))
        self.log_scale = nn.Parameter(torch.full((C,), math.log(3.0)))  # a few bins
        self._init_weights()

    def _init_weights(self) -> None:
        c = self.config
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.normal_(m.weight, mean=0.0, std=0.02)
                if m.bias is not None:
                    nn.init.zeros_(m.bias)
            elif isinstance(m, nn.Embedding):
                nn.init.normal_(m.weight, mean=0.0, std=0.02)
        for name, p in self.named_parameters():
            if name.endswith("c_proj.weight"):
                layers = c.n_layer if name.startswith("temporal") else c.dec_layer
                nn.init.normal_(p, mean=0.0, std=0.02 / math.sqrt(2 * layers))
        # Start at the linear predictor: heads output zeros but for the components' offsets,
        # spread over a bin around the location so that they differ from the start.
        if c.mixtures:
            nn.init.zeros_(self.head_mix.weight)
            with torch.no_grad():
                K = c.mixtures
                self.head_mix.bias.zero_()
                self.head_mix.bias[K : 2 * K] = torch.linspace(-0.5, 0.5, K) if K > 1 else 0.0
        if c.softmax:
            nn.init.zeros_(self.head_logits.weight)
        if c.contact_head:  # start at even odds, learned from the data's rate
            nn.init.zeros_(self.head_contact.weight)
        if c.linear_frames:
            with torch.no_grad():  # mu_lin = the previous frame's value
                self.loc_hist[:, : c.channels].copy_(torch.eye(c.channels))

    def num_params(self) -> int:
        return sum(p.numel() for p in self.parameters())

    # --------------------------------------------------------------------- pieces

    def values(self, bins: torch.Tensor) -> torch.Tensor:
        return (bins.to(self.log_scale.dtype) + 0.5) * (2.0 / self.config.bins) - 1.0

    def frame_embedding(self, bins: torch.Tensor) -> torch.Tensor:
        """(..., C) bins -> (..., D) temporal input of those frames (no position)."""
        t = self.temporal
        e = t.bin_emb(bins).flatten(-2)
        return t.frame_in(e) + t.value_in(self.values(bins))

    def condition_embedding(self, prefix: torch.Tensor) -> torch.Tensor:
        """(B, P) prefix ids -> (B, D) the sum of the four conditions' rows of cond_in."""
        rows = prefix[:, 1:] - (self.config.bins + 2)
        return self.temporal.cond_in(rows).sum(dim=1)

    def temporal_inputs(
        self,
        prefix: torch.Tensor,
        bins: torch.Tensor,
        start: int = 0,
        beats: torch.Tensor | None = None,
    ):
        """prefix (B, P) ids and bins (B, F, C) -> (B, P + F, D) with positions from start.
        beats (B, F + 1, 4): the beat features of the frames the positions P - 1 .. P + F - 1
        predict (zeros when None: no beat)."""
        c, t = self.config, self.temporal
        frames = self.frame_embedding(bins)
        if c.frame_conditions:
            frames = frames + self.condition_embedding(prefix)[:, None, :]
        x = torch.cat([t.wte(prefix), frames], dim=1)
        if c.beat_inputs and beats is not None:
            P = prefix.size(1)
            add = t.beat_in(beats.to(x.dtype)[:, : x.size(1) - P + 1])
            x = torch.cat([x[:, : P - 1], x[:, P - 1 :] + add], dim=1)
        n = x.size(1)
        if start + n > self.config.prefix + self.config.block_frames:
            raise ValueError(
                f"{start + n} temporal positions exceed the window of "
                f"{self.config.prefix + self.config.block_frames}"
            )
        pos = torch.arange(start, start + n, device=x.device)
        return t.drop(x + t.wpe(pos))

    def history(self, u: torch.Tensor) -> torch.Tensor:
        """(B, F, C) values of the window's frames -> (B, F, A*C) the linear path's history
        for predicting each frame: frames t-1 .. t-A, the oldest window frame standing in
        for frames before it, zeros for the window's first frame (no history)."""
        A = self.config.linear_frames
        B, Fr, C = u.shape
        t = torch.arange(Fr, device=u.device)
        feats = [u[:, (t - k).clamp(min=0)] for k in range(1, A + 1)]
        h = torch.cat(feats, dim=-1)
        return h * (t > 0).to(u.dtype)[None, :, None]

    def intra_mask(self, order: torch.Tensor) -> torch.Tensor:
        """(B, C) orders -> (B, C, C) mask[c, c'] = channel c' comes before channel c."""
        rank = torch.argsort(order, dim=-1)  # channel -> position
        return (rank[:, None, :] < rank[:, :, None]).to(self.log_scale.dtype)

    def linear_location(self, u: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
        """(B, F, C) values, (B, C) orders -> (B, F, C) mu_lin in bin units, canonical
        channel order: h + sum over earlier channels c' of W[c, c'] (u[c'] - h[c'])."""
        c = self.config
        z = self.loc_bias.expand_as(u)
        if c.linear_frames:
            z = z + self.history(u) @ self.loc_hist.T
            w = self.loc_intra[None] * self.intra_mask(order)  # (B, C, C)
            z = z + torch.einsum("bfj,bcj->bfc", u - z, w)
        return (z + 1.0) * (c.bins / 2.0)

    def decoder_inputs(
        self,
        ctx: torch.Tensor,
        bins: torch.Tensor,
        u: torch.Tensor,
        mu_lin: torch.Tensor,
        order: torch.Tensor,
    ) -> torch.Tensor:
        """Decoder inputs (B, F, C, d) in order positions. ctx (B, F, D) predicts frame f,
        whose bins (B, F, C), values u and locations mu_lin are in canonical order."""
        dec, c = self.decoder, self.config
        B, Fr, C = bins.shape
        idx = order[:, None, :].expand(B, Fr, C)
        bins_o, u_o = bins.gather(-1, idx), u.gather(-1, idx)
        loc_o = mu_lin.gather(-1, idx) * (2.0 / c.bins) - 1.0
        x = dec.ctx_in(ctx)[:, :, None, :]
        x = x + dec.query(order)[:, None] + dec.wpe.weight[None, None]
        x = x + loc_o[..., None] * dec.loc_in(order)[:, None]
        prev = (
            dec.prev_bin(bins_o[:, :, :-1])
            + dec.prev_chan(order[:, :-1])[:, None]
            + u_o[:, :, :-1, None] * dec.prev_value(order[:, :-1])[:, None]
        )
        start = self.dec_start.expand(B, Fr, 1, -1)
        return x + torch.cat([start, prev], dim=2)

    def head(
        self,
        y: torch.Tensor,
        mu_lin_o: torch.Tensor,
        log_scale_o: torch.Tensor,
        targets: torch.Tensor | None = None,
    ) -> torch.Tensor:
        c = self.config
        mix = self.head_mix(y) if c.mixtures else None
        logits = self.head_logits(y) if c.softmax else None
        return bin_log_probs(mix, logits, mu_lin_o, log_scale_o, c.bins, targets)

    def contact_log_probs(
        self,
        y: torch.Tensor,
        mu_lin: torch.Tensor,
        targets: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The contact channels' distribution over bins 0 and B - 1. y (..., 2, d) decoder
        outputs and mu_lin (..., 2) locations of channels 0 and 1. With targets (..., 2):
        log p(target); otherwise (..., 2, bins), -inf on every other bin."""
        c = self.config
        B = c.bins
        if c.contact_head:
            logit = (y * self.head_contact.weight).sum(-1) + self.head_contact.bias
            on, off = F.logsigmoid(logit), F.logsigmoid(-logit)
        else:  # the ordinary head, restricted to the two bins and renormalised
            ls = self.log_scale[:CONTACT_CHANNELS].expand_as(mu_lin)
            lp = self.head(y, mu_lin, ls)
            pair = torch.stack([lp[..., 0], lp[..., B - 1]], dim=-1)
            pair = pair - torch.logsumexp(pair, dim=-1, keepdim=True)
            off, on = pair[..., 0], pair[..., 1]
        if targets is not None:
            return torch.where(targets == B - 1, on, off)
        out = torch.full((*on.shape, B), -math.inf, dtype=on.dtype, device=on.device)
        out[..., 0] = off
        out[..., B - 1] = on
        return out

    # --------------------------------------------------------------------- whole windows

    def forward(
        self,
        prefix: torch.Tensor,
        bins: torch.Tensor,
        order: torch.Tensor | None = None,
        all_bins: bool = False,
        beats: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """prefix (B, P) ids, bins (B, F, C) of the window's frames, order (B, C) (default
        canonical), beats (B, F, 4) the beat features of those frames (`beat_features`; None:
        no beat). Returns log p (nats) of every channel of every frame, (B, F, C) in
        canonical channel order; with all_bins, (B, F, C, bins) log-probabilities of every
        bin (for parity tests and sampling references; -inf where the grammar allows none)."""
        c = self.config
        B, Fr, C = bins.shape
        if order is None:
            order = torch.arange(C, device=bins.device).expand(B, C)
        x = self.temporal_inputs(prefix, bins[:, :-1], beats=beats)
        for block in self.temporal.h:
            x = block(x)
        ctx = self.temporal.ln_f(x)[:, c.prefix - 1 :]  # (B, F, D)
        u = self.values(bins)
        mu_lin = self.linear_location(u, order)
        y = self.decoder_inputs(ctx, bins, u, mu_lin, order).reshape(B * Fr, C, -1)
        for block in self.decoder.h:
            y = block(y)
        y = self.decoder.ln_f(y).view(B, Fr, C, -1)
        idx = order[:, None, :].expand(B, Fr, C)
        mu_o = mu_lin.gather(-1, idx)
        ls_o = self.log_scale[order][:, None, :].expand(B, Fr, C)
        targets = None if all_bins else bins.gather(-1, idx)
        lp = self.head(y, mu_o, ls_o, targets)
        # Back to canonical channel order.
        inverse = torch.argsort(order, dim=-1)[:, None, :].expand(B, Fr, C)
        if all_bins:
            lp = lp.gather(2, inverse[..., None].expand(*inverse.shape, c.bins))
        else:
            lp = lp.gather(-1, inverse)
        K = self.contact_channels
        if K:  # the contact channels: bins 0 and B - 1 only
            y_k = y.gather(2, inverse[:, :, :K, None].expand(B, Fr, K, y.size(-1)))
            lp_k = self.contact_log_probs(y_k, mu_lin[..., :K], None if all_bins else bins[..., :K])
            lp = torch.cat([lp_k, lp[:, :, K:]], dim=2)
        return lp

    def loss(self, prefix, bins, valid, order=None, beats=None) -> torch.Tensor:
        """Mean nats per frame over valid (B, F) frames."""
        lp = self(prefix, bins, order, beats=beats)
        w = valid.to(lp.dtype)
        return -(lp.sum(-1) * w).sum() / w.sum().clamp(min=1.0)

    @torch.no_grad()
    def channel_bits(self, prefix, bins, order=None, beats=None) -> torch.Tensor:
        """(B, F, C) bits of every channel (canonical order)."""
        return -self(prefix, bins, order, beats=beats) / math.log(2.0)


# ----------------------------------------------------------------------------- linear init

RIDGE_GRID = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)


def _ridge_design(clips: list[np.ndarray], A: int, bins: int):
    """History features [frames t-1..t-A, 1] and values (frame t) of every frame t >= 1 of
    every clip, values u in [-1, 1]; the clip's first frame repeats for missing history."""
    xs, ys = [], []
    for fb in clips:
        if len(fb) < 2:
            continue
        u = (fb.astype(np.float64) + 0.5) * (2.0 / bins) - 1.0
        t = np.arange(1, len(u))
        hist = np.concatenate([u[np.maximum(t - k, 0)] for k in range(1, A + 1)], axis=1)
        xs.append(np.concatenate([hist, np.ones((len(t), 1))], axis=1))
        ys.append(u[t])
    return np.concatenate(xs), np.concatenate(ys)


def _ridge(X: np.ndarray, Y: np.ndarray, lam: float) -> np.ndarray:
    """Ridge weights (features x targets); the last feature, the intercept, unpenalised."""
    reg = lam * len(X) * np.eye(X.shape[1])
    reg[-1, -1] = 0.0
    return np.linalg.solve(X.T @ X + reg, X.T @ Y)


def _innovation_weights(R: np.ndarray, lam: float) -> np.ndarray:
    """W[c, c'] (c' < c): each channel's innovation on the earlier channels' innovations."""
    C = R.shape[1]
    G, W = R.T @ R, np.zeros((C, C))
    for ch in range(1, C):
        W[ch, :ch] = np.linalg.solve(G[:ch, :ch] + lam * len(R) * np.eye(ch), G[:ch, ch])
    return W


def _innovation_predict(R: np.ndarray, W: np.ndarray) -> np.ndarray:
    return R @ W.T  # row c: sum over c' < c (W is strictly lower triangular)


def fit_linear_paths(
    model: FrameLM, clips: list[np.ndarray], ridge: float | None = None, max_frames: int = 200_000
) -> dict:
    """Initialises the linear location path from ridge fits on training clips (bins, (T, C)
    arrays): h, each channel on the previous linear_frames frames; then, in canonical
    order, each channel's innovation (value - h) on the earlier channels' innovations. The
    penalty (times the frame count, on values in [-1, 1]) is picked from RIDGE_GRID by the
    mean absolute error of the whole prediction on every tenth clip held out of the fit
    (never on validation data), then both are refitted on all clips. Each channel's base
    log scale becomes the logistic scale of the final residuals (median absolute residual
    / ln 3, in bins). Returns the fit figures."""
    c = model.config
    A, B = c.linear_frames, c.bins
    if not A:
        return {}
    usable = [fb for fb in clips if len(fb) >= 2]
    if not usable:
        raise ValueError("fit_linear_paths: no clip of two frames or more")

    def fit(X, Y, lam):
        Wh = _ridge(X, Y, lam)
        return Wh, _innovation_weights(Y - X @ Wh, lam)

    def residual(X, Y, Wh, Wi):
        R = Y - X @ Wh
        return R - _innovation_predict(R, Wi)

    grid = {}
    if ridge is None:
        held = usable[::10] if len(usable) >= 4 else []
        if held:
            X, Y = _ridge_design([fb for i, fb in enumerate(usable) if i % 10], A, B)
            Xh, Yh = _ridge_design(held, A, B)
            for lam in RIDGE_GRID:
                grid[lam] = float(np.abs(residual(Xh, Yh, *fit(X, Y, lam))).mean() * B / 2)
            ridge = min(grid, key=grid.get)
        else:
            ridge = 1e-6
    X, Y = _ridge_design(usable, A, B)
    if len(X) > max_frames:
        keep = np.random.default_rng(0).choice(len(X), max_frames, replace=False)
        X, Y = X[keep], Y[keep]
    Wh, Wi = fit(X, Y, ridge)
    resid = residual(X, Y, Wh, Wi) * (B / 2.0)
    scales = np.maximum(0.2, np.median(np.abs(resid), axis=0) / math.log(3.0))
    with torch.no_grad():
        model.loc_hist.copy_(torch.from_numpy(Wh[:-1].T).float())
        model.loc_intra.copy_(torch.from_numpy(Wi).float())
        model.loc_bias.copy_(torch.from_numpy(Wh[-1]).float())
        model.log_scale.copy_(torch.from_numpy(np.log(scales)).float())
    return {
        "frames": int(len(X)),
        "ridge": ridge,
        "ridge_grid_mae_bins": grid,
        "median_scale_bins": float(np.median(scales)),
    }


def linear_path_parameters(model: FrameLM) -> list[nn.Parameter]:
    """The location path's weights: trained with a smaller learning rate and no weight
    decay (each weight multiplies up to A*C inputs, so a normal step moves the location by
    several bins)."""
    out = [model.loc_bias]
    if model.config.linear_frames:
        out += [model.loc_hist, model.loc_intra]
    return out
