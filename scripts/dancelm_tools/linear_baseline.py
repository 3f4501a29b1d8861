"""A linear autoregressive baseline over the tokens of a corpus (scripts/evaluate.py).

Each channel c of frame t is predicted from the dequantized values (bin centres,
docs/FORMAT.md 2.3) of the previous `history` frames and of the earlier channels of the
same frame (canonical channel order):

    mu[t, c] = v[t-1, c] + b_c + sum_k A_k[c, :] . v[t-k] + W[c, :c] . v[t, :c]

(the previous value is the offset, so the ridge penalty shrinks towards the previous-frame
predictor rather than towards the mean), and the bin's probability is the mass that a
Laplace distribution centred on mu with the channel's scale s_c puts on the bin's interval
[lo + b w, lo + (b + 1) w); bin 0 takes the whole lower tail and bin B-1 the upper one, so
the B probabilities of a channel sum to 1 exactly. Frame t < history uses the t frames it
has: a separate fit per history length (0 to `history`), each on the same train rows.
Frame 0 has no previous value, so its target is the value itself (shrunk towards the mean).
Every frame of a clip is scored; nothing is paid for separators (the grammar implies them).

Fitting (`LinearBaseline.fit`):
- ridge regression on standardised features (each column z-scored on the fit rows), the
  intercept unpenalised, solved from one Gram matrix of all columns accumulated clip by
  clip (so memory does not grow with the corpus);
- the ridge penalty is picked per channel from RIDGE_GRID by cross-validation over whole
  train clips: the takes (motion_stats.take_of) are dealt into CV_FOLDS folds, each fold
  scored (frames t >= history) under the fit on the others, the bits summed; with a
  single take the last HOLDOUT_FRACTION of each clip is held out instead. The split being
  scored is never looked at. The model is then refitted on all of train;
- each channel's scale is robust: s_c = median(|residual|) / ln 2 over the train rows (the
  median of |x| of a Laplace(0, s) is s ln 2; unlike the mean absolute residual it ignores
  the rare large jumps, e.g. an axis-angle vector flipping near pi), floored at
  MIN_SCALE_BINS bin widths; the models of frames t < history take the larger of that and
  the same figure over the train clips' own frame t.

numpy's BLAS should run on one thread on a busy machine (evaluate.py sees to it with
threadpoolctl): the products are small and spinning BLAS threads made a fit 5x slower.

Names to import: LinearBaseline, laplace_log2_mass, dequantize, spec_ranges, HISTORY,
RIDGE_GRID.

    lb = LinearBaseline.fit(corpus, "train")            # or a list of the corpus's clips
    bits = lb.token_bits(corpus.frame_bins(clip))       # (frames, channels) bits
    totals, frames = lb.channel_bits([corpus.frame_bins(c) for c in corpus.split("val")])
    logp = lb.log2_probs(frame_bins)                     # (frames, channels, bins)
    mu, scale = lb.locations(frame_bins)                 # Laplace centres and scales
    coef = lb.coefficients(units="bins")                 # to initialise linear paths
"""

from __future__ import annotations

import json
import math

import numpy as np

from dancelm_tools.motion_stats import take_of

HISTORY = 4
RIDGE_GRID = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)
CV_FOLDS = 4
HOLDOUT_FRACTION = 0.2
MIN_SCALE_BINS = 0.05
LN2 = math.log(2.0)


def spec_ranges(spec) -> tuple[np.ndarray, np.ndarray, int]:
    """(lo, hi, bins) of a tokenizer spec (JSON text, dict, or dancelm_native.Tokenizer)."""
    if hasattr(spec, "spec_json"):
        spec = spec.spec_json()
    if isinstance(spec, str):
        spec = json.loads(spec)
    lo = np.array([c["lo"] for c in spec["channels"]], dtype=np.float64)
    hi = np.array([c["hi"] for c in spec["channels"]], dtype=np.float64)
    return lo, hi, int(spec["bins"])


def dequantize(frame_bins: np.ndarray, lo: np.ndarray, hi: np.ndarray, bins: int) -> np.ndarray:
    """(T, C) bin ids -> (T, C) bin centres lo + (b + 1/2)(hi - lo)/B."""
    return lo + (np.asarray(frame_bins, dtype=np.float64) + 0.5) * ((hi - lo) / bins)


def _log1mexp(x: np.ndarray) -> np.ndarray:
    """log(1 - exp(-x)) for x > 0 (inf gives 0), accurate for small and large x."""
    with np.errstate(divide="ignore"):
        return np.where(x > LN2, np.log1p(-np.exp(-x)), np.log(-np.expm1(-x)))


def laplace_log2_mass(a: np.ndarray, b: np.ndarray, mu: np.ndarray, s: np.ndarray) -> np.ndarray:
    """log2 of the mass of Laplace(mu, s) on [a, b] (a < b; a may be -inf, b +inf),
    computed in log space so that far tails do not underflow to zero."""
    a, b, mu, s = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (a, b, mu, s)))
    za, zb = (a - mu) / s, (b - mu) / s
    out = np.empty(za.shape)
    below = zb <= 0.0  # the whole interval left of the centre
    above = za >= 0.0  # ... right of it
    mid = ~(below | above)
    with np.errstate(invalid="ignore"):  # inf - inf where a bin is a whole tail
        out[below] = -LN2 + zb[below] + _log1mexp(zb[below] - za[below])
        out[above] = -LN2 - za[above] + _log1mexp(zb[above] - za[above])
    out[mid] = np.log1p(-0.5 * (np.exp(za[mid]) + np.exp(-zb[mid])))
    return out / LN2


def _bin_edges(b: np.ndarray, lo: np.ndarray, width: np.ndarray, bins: int):
    """Lower and upper edge of bin b of each channel, the edge bins open to the tails."""
    a = np.where(b <= 0, -np.inf, lo + b * width)
    e = np.where(b >= bins - 1, np.inf, lo + (b + 1) * width)
    return a, e


class _Gram:
    """Sums of x and x x^T over rows of [v[t-1], ..., v[t-H], v[t]] (t >= H)."""

    def __init__(self, channels: int, history: int):
        n = channels * (history + 1)
        self.n, self.s, self.ss = 0, np.zeros(n), np.zeros((n, n))
        self.history = history

    def add(self, values: np.ndarray) -> "_Gram":
        x = _rows(values, self.history)
        if len(x):
            self.n += len(x)
            self.s += x.sum(axis=0)
            self.ss += x.T @ x
        return self

    def __add__(self, other: "_Gram") -> "_Gram":
        out = _Gram(len(self.s) // (self.history + 1), self.history)
        out.n, out.s, out.ss = self.n + other.n, self.s + other.s, self.ss + other.ss
        return out

    def __sub__(self, other: "_Gram") -> "_Gram":
        out = _Gram(len(self.s) // (self.history + 1), self.history)
        out.n, out.s, out.ss = self.n - other.n, self.s - other.s, self.ss - other.ss
        return out


def _rows(values: np.ndarray, history: int) -> np.ndarray:
    """(T - H, (H + 1) C): for each t >= H, [v[t-1], ..., v[t-H], v[t]]."""
    T = len(values)
    if T <= history:
        return np.zeros((0, values.shape[1] * (history + 1)))
    blocks = [values[history - k : T - k] for k in range(1, history + 1)] + [values[history:]]
    return np.concatenate(blocks, axis=1)


def _folds(groups: list, count: int) -> list[int]:
    """Fold of each clip: its group's position among the sorted groups, modulo count."""
    order = {g: i for i, g in enumerate(sorted(set(groups), key=str))}
    return [order[g] % count for g in groups]


class LinearBaseline:
    """Ridge AR predictor + discretised Laplace per channel; see the module notes."""

    def __init__(self, lo, hi, bins: int, history: int = HISTORY):
        self.lo, self.hi, self.bins = np.asarray(lo, float), np.asarray(hi, float), int(bins)
        self.width = (self.hi - self.lo) / self.bins
        self.channels = len(self.lo)
        self.history = history
        # Per history length k (0..H): weights[k] (C, k*C + C) on [v[t-1..t-k], v[t]] in
        # value units (the current-frame block strictly lower triangular), intercept[k] (C,)
        # and scale[k] (C,); for k >= 1 the previous value v[t-1, c] is added as well.
        self.weights: list[np.ndarray] = []
        self.intercept: list[np.ndarray] = []
        self.scale: list[np.ndarray] = []
        self.ridge = np.zeros(self.channels)
        self.ridge_grid_bits: dict[float, float] = {}
        self.ridge_folds = 0
        self.fit_frames = 0

    # ------------------------------------------------------------------ fitting

    @classmethod
    def fit(
        cls,
        corpus,
        clips: list[dict] | str = "train",
        history: int = HISTORY,
        ridge: float | None = None,
    ) -> "LinearBaseline":
        """Fits on a corpus's clips, or on the clips of a split named by a string; the
        clips of one take (motion_stats.take_of) share a fold when the penalty is picked."""
        clips = corpus.split(clips) if isinstance(clips, str) else clips
        lo, hi, bins = spec_ranges(corpus.spec_json)
        return cls.fit_frame_bins(
            [corpus.frame_bins(c) for c in clips],
            lo,
            hi,
            bins,
            history=history,
            ridge=ridge,
            groups=[take_of(c) for c in clips],
        )

    @classmethod
    def fit_frame_bins(
        cls,
        train: list[np.ndarray],
        lo,
        hi,
        bins: int,
        history: int = HISTORY,
        ridge: float | None = None,
        groups: list | None = None,
    ) -> "LinearBaseline":
        """Fits on a list of (frames, channels) bin arrays. `ridge` fixes the penalty;
        None picks it per channel by cross-validation over whole clips (module notes);
        `groups` (one key per array, e.g. the take) keeps related clips in one fold."""
        self = cls(lo, hi, bins, history)
        keep = [i for i, fb in enumerate(train) if len(fb) > history]
        if not keep:
            raise ValueError(f"the linear baseline needs clips of more than {history} frames")
        values = [dequantize(train[i], self.lo, self.hi, self.bins) for i in keep]
        groups = [groups[i] for i in keep] if groups is not None else list(range(len(keep)))
        grams = [_Gram(self.channels, history).add(v) for v in values]
        total = sum(grams[1:], grams[0])
        if ridge is None:
            self.ridge = self._pick_ridge(values, groups, grams, total)
        else:
            self.ridge = np.full(self.channels, float(ridge))
        self._solve(total, self.ridge, range(history + 1))
        self._fit_scales(values, range(history + 1))
        self.fit_frames = int(sum(len(v) for v in values))
        return self

    def _pick_ridge(self, values, groups, grams, total) -> np.ndarray:
        """Per channel, the RIDGE_GRID value with the fewest held-out bits over
        CV_FOLDS folds of whole clips (one clip: its last HOLDOUT_FRACTION held out)."""
        H = self.history
        n_folds = min(CV_FOLDS, len(set(groups)))
        if n_folds >= 2:
            fold = _folds(groups, n_folds)
            splits = []
            for f in range(n_folds):
                held = [v for v, g in zip(values, fold) if g == f]
                fit = [v for v, g in zip(values, fold) if g != f]
                gram = total
                for gr, g in zip(grams, fold):
                    if g == f:
                        gram = gram - gr
                splits.append((fit, gram, held))
        else:
            splits = []
            for v in values:
                cut = int(round(len(v) * (1.0 - HOLDOUT_FRACTION)))
                if cut > H and len(v) > cut:
                    splits.append(
                        ([v[:cut]], _Gram(self.channels, H).add(v[:cut]), [v[cut - H :]])
                    )  # held-out rows start at cut
            if not splits:
                raise ValueError("clips too short to hold out a part for the ridge penalty")
        grid_bits = np.zeros((len(RIDGE_GRID), self.channels))
        frames = 0
        for fit, gram, held in splits:
            frames += sum(len(v) - H for v in held)
            for i, lam in enumerate(RIDGE_GRID):
                trial = LinearBaseline(self.lo, self.hi, self.bins, H)
                trial._solve(gram, np.full(self.channels, lam), [H])
                trial._fit_scales(fit, [H])
                for v in held:
                    grid_bits[i] += trial._row_bits(v, H).sum(axis=0)
        self.ridge_folds = len(splits)
        self.ridge_grid_bits = {
            lam: float(grid_bits[i].sum() / frames) for i, lam in enumerate(RIDGE_GRID)
        }
        return np.array(RIDGE_GRID)[grid_bits.argmin(axis=0)]

    def _solve(self, g: _Gram, ridge: np.ndarray, ks) -> None:
        H, C = self.history, self.channels
        mean = g.s / g.n
        cov = g.ss / g.n - np.outer(mean, mean)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
        std = np.where(std > 1e-12, std, 1.0)
        corr = cov / np.outer(std, std)
        cur = H * C  # column of v[t, 0]
        if not self.weights:
            self.weights, self.intercept = [None] * (H + 1), [None] * (H + 1)
        for k in ks:
            # Channel c's features are [v[t-1..t-k], v[t, :c]]: with the columns in that
            # order, a leading block of one matrix. The leading block of the inverse of a
            # lower-triangular Cholesky factor is the inverse of the block's own factor,
            # so one factorisation per penalty serves every channel (and keeps the number
            # of LAPACK calls small: they are slow when BLAS threads meet a busy machine).
            cols = np.r_[np.arange(k * C), cur + np.arange(C)].astype(int)
            r = corr[np.ix_(cols, cols)]
            w_k = np.zeros((C, k * C + C))
            b_k = np.zeros(C)
            for lam in np.unique(ridge):
                linv = np.linalg.inv(np.linalg.cholesky(r + lam * np.eye(len(cols))))
                for c in np.flatnonzero(ridge == lam):
                    m = k * C + c  # features of channel c: the first m of `cols`
                    # target y = v[t, c] - v[t-1, c] (k >= 1) or v[t, c] (k = 0), as a
                    # combination of standardised columns: y = sum_j a_j z_j + const.
                    a = np.zeros(len(mean))
                    a[cur + c] = std[cur + c]
                    if k >= 1:
                        a[c] -= std[c]
                    rhs = corr[cols[:m]] @ a
                    beta = linv[:m, :m].T @ (linv[:m, :m] @ rhs)
                    w = beta / std[cols[:m]]  # value units
                    w_k[c, :m] = w
                    b_k[c] = (mean[cur + c] - (mean[c] if k >= 1 else 0.0)) - w @ mean[cols[:m]]
            self.weights[k], self.intercept[k] = w_k, b_k

    def _fit_scales(self, values: list[np.ndarray], ks) -> None:
        """Robust scales: median |residual| / ln 2 on the rows t >= H; a model of fewer
        frames of history (k < H, used for frame k only) takes the larger of that and the
        same figure on the clips' own frame k (whose history starts at a clip's first
        frame, where the root steps are 0 by definition)."""
        H = self.history
        if not self.scale:
            self.scale = [None] * (H + 1)
        floor = MIN_SCALE_BINS * self.width
        for k in ks:
            res = np.concatenate([self._residuals(v, k) for v in values])
            s = np.maximum(np.median(np.abs(res), axis=0) / LN2, floor)
            if k < H:
                first = np.stack([v[k] - self._location(v[: k + 1], k, k)[0] for v in values])
                s = np.maximum(s, np.median(np.abs(first), axis=0) / LN2)
            self.scale[k] = s

    # ------------------------------------------------------------------ prediction

    def _features(self, values: np.ndarray, k: int, start: int) -> np.ndarray:
        """Rows t = start.. of [v[t-1], ..., v[t-k], v[t]] (needs start >= k)."""
        T = len(values)
        blocks = [values[start - j : T - j] for j in range(1, k + 1)] + [values[start:]]
        return np.concatenate(blocks, axis=1)

    def _location(self, values: np.ndarray, k: int, start: int) -> np.ndarray:
        x = self._features(values, k, start)
        mu = x @ self.weights[k].T + self.intercept[k]
        if k >= 1:
            mu += values[start - 1 : len(values) - 1]
        return mu

    def _residuals(self, values: np.ndarray, k: int) -> np.ndarray:
        start = self.history  # every k is fitted on the same rows t >= H
        return values[start:] - self._location(values, k, start)

    def _row_bits(self, values: np.ndarray, k: int, start: int | None = None) -> np.ndarray:
        start = self.history if start is None else start
        mu = self._location(values, k, start)
        b = np.rint((values[start:] - self.lo) / self.width - 0.5).astype(int)
        a, e = _bin_edges(b, self.lo, self.width, self.bins)
        return -laplace_log2_mass(a, e, mu, self.scale[k])

    def locations(self, frame_bins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T, C) Laplace centres and (T, C) scales, in value units, for every frame."""
        v = dequantize(frame_bins, self.lo, self.hi, self.bins)
        T = len(v)
        mu, s = np.zeros(v.shape), np.zeros(v.shape)
        for t in range(min(T, self.history)):
            mu[t] = self._location(v[: t + 1], t, t)[0]
            s[t] = self.scale[t]
        if T > self.history:
            mu[self.history :] = self._location(v, self.history, self.history)
            s[self.history :] = self.scale[self.history]
        return mu, s

    def token_bits(self, frame_bins: np.ndarray) -> np.ndarray:
        """(T, C) bits of each channel's bin, every frame of the clip scored."""
        fb = np.asarray(frame_bins)
        mu, s = self.locations(fb)
        a, e = _bin_edges(fb, self.lo, self.width, self.bins)
        return -laplace_log2_mass(a, e, mu, s)

    def log2_probs(self, frame_bins: np.ndarray) -> np.ndarray:
        """(T, C, bins) log2 probability of every bin of every channel, given the
        frame's true history and earlier channels (teacher forcing)."""
        mu, s = self.locations(np.asarray(frame_bins))
        b = np.arange(self.bins)
        a, e = _bin_edges(
            b[None, None, :], self.lo[None, :, None], self.width[None, :, None], self.bins
        )
        return laplace_log2_mass(a, e, mu[..., None], s[..., None])

    def channel_bits(self, frame_bins_list: list[np.ndarray]) -> tuple[np.ndarray, int]:
        """(per-channel bit totals over all frames of all clips, frames)."""
        totals = np.zeros(self.channels)
        frames = 0
        for fb in frame_bins_list:
            if len(fb):
                totals += self.token_bits(fb).sum(axis=0)
                frames += len(fb)
        return totals, frames

    # ------------------------------------------------------------------ export

    def coefficients(self, units: str = "value") -> dict:
        """The fitted model of frames with full history, for initialising linear paths:
        mu[t, c] = v[t-1, c] + intercept[c] + sum_k history[k-1][c] . v[t-k]
                   + same_frame[c] . v[t] (same_frame strictly lower triangular),
        with `scale` the Laplace scale. units="bins" gives the same in continuous bin
        indices u = (v - lo) / w - 1/2 (bin b's centre is u = b)."""
        H, C = self.history, self.channels
        w = self.weights[H]
        hist = [w[:, (k - 1) * C : k * C].copy() for k in range(1, H + 1)]
        same = w[:, H * C :].copy()
        icpt = self.intercept[H].copy()
        scale = self.scale[H].copy()
        if units == "bins":
            # v = lo + (u + 1/2) w  =>  each coefficient scales by w_in / w_out and the
            # constant absorbs lo + w/2 of every input and of the output.
            ratio = self.width[None, :] / self.width[:, None]
            centre = self.lo + 0.5 * self.width
            icpt = icpt + sum(h @ centre for h in hist) + same @ centre
            icpt = icpt / self.width  # v[t-1, c] - v_out both carry lo + w/2: they cancel
            hist = [h * ratio for h in hist]
            same = same * ratio
            scale = scale / self.width
        elif units != "value":
            raise ValueError(f"units must be 'value' or 'bins', not {units!r}")
        return {
            "units": units,
            "history": hist,
            "same_frame": same,
            "intercept": icpt,
            "scale": scale,
            "ridge": self.ridge.copy(),
        }
