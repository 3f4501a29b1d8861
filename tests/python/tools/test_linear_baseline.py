"""The linear autoregressive baseline (scripts/dancelm_tools/linear_baseline.py): discretised
Laplace masses by hand, coefficients and bits against a direct numpy reference, probabilities
that sum to 1, and a win over the previous-frame baseline on smooth self-made motion."""

import math

import numpy as np
import pytest
from corpus_fixtures import write_aist_folder

from dancelm_tools.corpus import Corpus
from dancelm_tools.evaluation import PreviousFrame, baseline_bits, fit_marginal
from dancelm_tools.linear_baseline import LinearBaseline, dequantize, laplace_log2_mass
from dancelm_tools.prepare import prepare_corpus


@pytest.fixture(scope="module")
def smooth_corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("linear")
    aist = write_aist_folder(root / "aist", seconds=8.0)
    prepare_corpus(
        str(root / "corpus"), aist=[str(aist)], bins=64, progress=False, log=lambda s: None
    )
    return Corpus(str(root / "corpus"))


def test_laplace_masses_by_hand():
    # Laplace(0, 1): F(x) = e^x / 2 below 0, 1 - e^-x / 2 above.
    cases = [
        ((0.0, 1.0), 0.5 * (1 - math.exp(-1))),  # right of the centre
        ((-2.0, -1.0), 0.5 * (math.exp(-1) - math.exp(-2))),  # left of it
        ((-0.5, 0.5), 1 - math.exp(-0.5)),  # straddling it
        ((-math.inf, -1.0), 0.5 * math.exp(-1)),  # the lower tail
        ((2.0, math.inf), 0.5 * math.exp(-2)),  # the upper tail
        ((-math.inf, math.inf), 1.0),
    ]
    for (a, b), p in cases:
        assert 2 ** laplace_log2_mass(a, b, 0.0, 1.0) == pytest.approx(p, rel=1e-12), (a, b)
    # Location and scale: Laplace(3, 2) on [3, 5) is Laplace(0, 1) on [0, 1).
    assert laplace_log2_mass(3.0, 5.0, 3.0, 2.0) == pytest.approx(math.log2(cases[0][1]))
    # A bin 2000 scales away has a tiny but finite, exact mass: no underflow to -inf.
    far = laplace_log2_mass(2000.0, 2001.0, 0.0, 1.0)
    assert far == pytest.approx((-2000 + math.log(0.5 * (1 - math.exp(-1)))) / math.log(2))


def _walk(frames, channels, seed):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(0.0, 0.08, (frames, channels)), axis=0) + 0.5 * np.sin(
        np.arange(frames)[:, None] * 0.1 + np.arange(channels)
    )


def test_coefficients_and_bits_match_a_direct_numpy_reference():
    bins, channels, ridge, H = 16, 3, 0.01, 4
    lo, hi = np.full(channels, -2.0), np.full(channels, 2.0)
    width = (hi - lo) / bins
    train = [
        np.clip(np.floor((_walk(n, channels, s) - lo) / width), 0, bins - 1).astype(int)
        for n, s in ((40, 1), (33, 2))
    ]
    lb = LinearBaseline.fit_frame_bins(train, lo, hi, bins, ridge=ridge)

    # The reference: explicit design rows, z-scored columns, the normal equations solved
    # channel by channel, target = value - previous value.
    values = [dequantize(fb, lo, hi, bins) for fb in train]
    rows = np.concatenate(
        [
            np.concatenate([v[H - k : len(v) - k] for k in range(1, H + 1)] + [v[H:]], axis=1)
            for v in values
        ]
    )
    for c in range(channels):
        x = rows[:, : H * channels + c]
        y = rows[:, H * channels + c] - rows[:, c]
        mean, std = x.mean(axis=0), x.std(axis=0)
        z = (x - mean) / std
        beta = np.linalg.solve(
            z.T @ z / len(z) + ridge * np.eye(z.shape[1]), z.T @ (y - y.mean()) / len(z)
        )
        w = beta / std
        b = y.mean() - w @ mean
        np.testing.assert_allclose(lb.weights[H][c, : H * channels + c], w, rtol=1e-8, atol=1e-10)
        assert lb.weights[H][c, H * channels + c :].tolist() == [0.0] * (channels - c)
        assert lb.intercept[H][c] == pytest.approx(b, abs=1e-10)
        res = y - (x @ w + b)
        assert lb.scale[H][c] == pytest.approx(
            max(np.median(np.abs(res)) / math.log(2), 0.05 * width[c])
        )

    # Bits of a new clip, frame by frame, from the CDF directly.
    clip = np.clip(np.floor((_walk(12, channels, 7) - lo) / width), 0, bins - 1).astype(int)
    v = dequantize(clip, lo, hi, bins)
    got = lb.token_bits(clip)

    def cdf(x, mu, s):
        return 0.5 * math.exp((x - mu) / s) if x < mu else 1 - 0.5 * math.exp(-(x - mu) / s)

    for t in range(len(clip)):
        k = min(t, H)
        feats = np.concatenate([v[t - j] for j in range(1, k + 1)] + [v[t]])
        for c in range(channels):
            mu = lb.intercept[k][c] + lb.weights[k][c] @ feats + (v[t - 1, c] if k else 0.0)
            s = lb.scale[k][c]
            b = clip[t, c]
            upper = 1.0 if b == bins - 1 else cdf(lo[c] + (b + 1) * width[c], mu, s)
            lower = 0.0 if b == 0 else cdf(lo[c] + b * width[c], mu, s)
            assert got[t, c] == pytest.approx(-math.log2(upper - lower), rel=1e-9), (t, c)


def test_probabilities_sum_to_one_and_match_the_bits(smooth_corpus):
    lb = LinearBaseline.fit(smooth_corpus)
    fb = smooth_corpus.frame_bins(smooth_corpus.split("val")[0])
    logp = lb.log2_probs(fb)
    assert logp.shape == (len(fb), fb.shape[1], smooth_corpus.tokenizer.bins)
    np.testing.assert_allclose((2.0**logp).sum(axis=2), 1.0, atol=1e-12)
    picked = np.take_along_axis(logp, fb[:, :, None], axis=2)[:, :, 0]
    np.testing.assert_allclose(lb.token_bits(fb), -picked, rtol=1e-12)
    # A clip shorter than the history is scored on every frame it has.
    short = lb.token_bits(fb[:3])
    assert short.shape == (3, fb.shape[1]) and np.isfinite(short).all()
    np.testing.assert_allclose(short, lb.token_bits(fb)[:3])


def test_bin_unit_coefficients_give_the_same_locations(smooth_corpus):
    lb = LinearBaseline.fit(smooth_corpus)
    fb = smooth_corpus.frame_bins(smooth_corpus.split("val")[0])
    mu, s = lb.locations(fb)
    coef = lb.coefficients(units="bins")
    u = fb.astype(float)  # bin b's centre is u = b
    H = lb.history
    want = (mu[H:] - lb.lo) / lb.width - 0.5
    got = u[H - 1 : -1] + coef["intercept"] + u[H:] @ coef["same_frame"].T
    for k, a in enumerate(coef["history"], start=1):
        got += u[H - k : len(u) - k] @ a.T
    np.testing.assert_allclose(got, want, atol=1e-8)
    np.testing.assert_allclose(coef["scale"], s[H] / lb.width)


def test_linear_beats_previous_frame_on_smooth_motion(smooth_corpus):
    c = smooth_corpus
    train = [c.frame_bins(x) for x in c.split("train")]
    val = [c.frame_bins(x) for x in c.split("val")]
    marginal = fit_marginal(train, c.tokenizer.bins)
    prev = PreviousFrame(train, c.tokenizer.bins)
    prev_best = min(
        baseline_bits(val, marginal, prev.log2_table(beta))[1].sum()
        for beta in (0.25, 1.0, 4.0, 16.0, 64.0)
    )
    lb = LinearBaseline.fit(c)
    totals, frames = lb.channel_bits(val)
    assert frames == sum(len(v) for v in val)
    # Sines are exactly linear in their past: far better than holding the last bin.
    assert totals.sum() < 0.7 * prev_best, (totals.sum() / frames, prev_best / frames)
    # The penalty was picked on held-out train frames, from the grid.
    assert lb.ridge_grid_bits and set(lb.ridge) <= set(lb.ridge_grid_bits)
