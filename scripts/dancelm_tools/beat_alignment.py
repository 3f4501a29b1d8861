"""Does a dance follow the beats it was asked to follow (scripts/evaluate.py)?

Beat Alignment Score, **Bailando's** definition (Li et al. 2022, its `calc_ba_score`; AIST++'s
own score is the mirror image, a mean over kinematic beats): for each music beat b of the
dance's span, exp(-d(b)^2 / (2 sigma^2)), d(b) the distance (s) from b to the nearest
kinematic beat of the motion; the mean over the music beats. SIGMA_S = 0.05 s (Bailando's
sigma of 3 frames at its 60 fps). Kinematic beats: the local minima of the joints' speed,
the one definition of scripts/dancelm_tools/kinematic_beats.py (joint_speed, kinematic_beats:
the mean world speed of the 24 joints, Gaussian-smoothed by 5/60 s), all minima counted.
1 = a kinematic beat on every music beat; motion whose minima fall anywhere scores about
sqrt(2 pi) sigma / (gap between minima).

Tempo following: the dominant period of the joints' speed (the first peak of its
autocorrelation, mean removed, over lags PERIOD_RANGE_S, that reaches PEAK_SHARE = 0.9 of the
highest: a period's multiples peak as high), against the requested beat period P = 60 / bpm: a run
follows the tempo when that period is within TEMPO_TOLERANCE (5%) of P, 2P or P/2.

The cases of evaluate.py (beat_report):
- requested: generated with a tempo and a first beat (bpm, first_beat of
  dancelm_native.Model.generate), scored against that grid;
- no_beat: the same requests (conditions, seed) with no beat, scored against the same grid;
- random_phase: the requested dances against their grid shifted by a random fraction of a beat
  (seeded): what the score is when the grid and the motion are unrelated;
- real: the split's takes with a beat (corpus index `beat.has_beat`): the phase fitted
  (kinematic_beats.fit_phase, at the take's tempo) on the first half of each take's decoded
  motion and scored on the second half, so the reference is not flattered by its own fit;
  with its random-phase control too.

Names to import: bas, beat_grid, dominant_period, follows_tempo, real_take_bas, beat_report,
SIGMA_S, TEMPO_TOLERANCE, PERIOD_RANGE_S, PEAK_SHARE.
"""

from __future__ import annotations

import time

import numpy as np

from dancelm_tools.kinematic_beats import fit_phase, joint_speed, kinematic_beats

SIGMA_S = 0.05  # Bailando's 3 frames at 60 fps
TEMPO_TOLERANCE = 0.05
PERIOD_RANGE_S = (0.2, 2.5)  # lags searched for the dominant period
PEAK_SHARE = 0.9  # of the highest autocorrelation peak, for the period's peak


def motion_beats(positions: np.ndarray, fps: float) -> np.ndarray:
    """Kinematic beat times (s) of (T, joints, 3) positions (kinematic_beats.py's rule)."""
    return kinematic_beats(joint_speed(positions, fps), fps)[0]


def beat_grid(bpm: float, first_beat_s: float, start_s: float, stop_s: float) -> np.ndarray:
    """Beat times (s) of a steady tempo with a beat at first_beat_s, within [start_s, stop_s]."""
    if not bpm > 0:
        raise ValueError(f"bpm must be positive, got {bpm}")
    period = 60.0 / bpm
    k0 = np.ceil((start_s - first_beat_s) / period - 1e-9)
    k1 = np.floor((stop_s - first_beat_s) / period + 1e-9)
    return first_beat_s + np.arange(k0, k1 + 1) * period


def bas(music_beats: np.ndarray, kin_beats: np.ndarray, sigma_s: float = SIGMA_S) -> float:
    """Bailando's Beat Alignment Score (module notes); NaN without music beats, 0 without
    kinematic beats."""
    music = np.asarray(music_beats, dtype=np.float64)
    kin = np.asarray(kin_beats, dtype=np.float64)
    if not len(music):
        return float("nan")
    if not len(kin):
        return 0.0
    d = np.abs(music[:, None] - kin[None, :]).min(axis=1)
    return float(np.mean(np.exp(-(d**2) / (2 * sigma_s**2))))


def clip_bas(positions: np.ndarray, fps: float, bpm: float, first_beat_s: float) -> float:
    """BAS of motion against a steady grid over the motion's span."""
    kin = motion_beats(positions, fps)
    return bas(beat_grid(bpm, first_beat_s, 0.0, (len(positions) - 1) / fps), kin)


def dominant_period(positions: np.ndarray, fps: float, lags_s=PERIOD_RANGE_S) -> float:
    """The period (s) of the joints' speed: the first peak (local maximum) of its
    autocorrelation within lags_s that reaches PEAK_SHARE of the highest, refined by a
    parabola; NaN when there is none."""
    s = joint_speed(positions, fps)
    s = s - s.mean()
    n = len(s)
    lo, hi = max(1, int(np.floor(lags_s[0] * fps))), min(n - 2, int(np.ceil(lags_s[1] * fps)))
    if hi <= lo + 1 or not np.any(s):
        return float("nan")
    ac = np.array([np.dot(s[: n - k], s[k:]) / (n - k) for k in range(lo - 1, hi + 2)])
    inner = ac[1:-1]
    peaks = np.where((inner > ac[:-2]) & (inner >= ac[2:]))[0]
    if not len(peaks) or inner[peaks].max() <= 0:  # no peak, or none that repeats
        return float("nan")
    # The shortest lag whose peak is nearly the highest: the multiples of a period peak as
    # high as the period itself.
    i = peaks[inner[peaks] >= PEAK_SHARE * inner[peaks].max()][0] + 1
    a, b, c = ac[i - 1], ac[i], ac[i + 1]
    curvature = a - 2 * b + c
    offset = 0.5 * (a - c) / curvature if curvature < 0 else 0.0
    return float((lo - 1 + i + offset) / fps)


def follows_tempo(period_s: float, bpm: float, tolerance: float = TEMPO_TOLERANCE) -> bool:
    """Whether a period is within `tolerance` of the beat period, its double or its half."""
    if not np.isfinite(period_s):
        return False
    beat = 60.0 / bpm
    return any(abs(period_s / (m * beat) - 1.0) <= tolerance for m in (0.5, 1.0, 2.0))


def real_take_bas(positions: np.ndarray, fps: float, bpm: float, rng) -> dict | None:
    """The phase fitted on the first half of a take, BAS on the second half (and against a
    random shift of that grid); None when a half is too short for beats."""
    half = len(positions) // 2
    if half < 8:
        return None
    times, weights = kinematic_beats(joint_speed(positions[: half + 1], fps), fps)
    fit = fit_phase(times, weights, bpm)
    if fit.beats < 2:
        return None
    period = 60.0 / bpm
    second = positions[half:]
    start = half / fps
    kin = motion_beats(second, fps) + start
    stop = (len(positions) - 1) / fps
    grid = beat_grid(bpm, fit.offset * period, start, stop)
    shifted = grid + rng.uniform(0.0, 1.0) * period
    shifted = shifted[shifted <= stop]
    return {
        "bas": bas(grid, kin),
        "random_phase_bas": bas(shifted, kin),
        "fitted_on_beats": fit.beats,
        "fit": fit.fit,
    }


def _mean(values) -> float | None:
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else None


def beat_report(
    native, corpus, split: str, args, guidance: float | None, log=print, genres=()
) -> dict:
    """The cases of the module notes. args: beat_seconds, beat_tempi (list of bpm),
    beat_seeds, seed, temperature, top_p, threads. The runs take `genres` in turn (dancer
    and music none; every condition none without genres)."""
    tok = corpus.tokenizer
    fps = tok.fps
    frames = int(round(args.beat_seconds * fps))
    rng = np.random.default_rng(args.seed + 20)
    runs = []
    t0 = time.time()
    genres = list(genres) or [None]
    for i, bpm in enumerate(args.beat_tempi):
        genre = genres[i % len(genres)]
        conditions = {"genre": genre} if genre else {}
        period = 60.0 / bpm
        first_beat = float(rng.uniform(0.0, 1.0)) * period * fps  # frames
        common = dict(
            conditions=conditions,
            seed=args.seed + 30 + i,
            variations=args.beat_seeds,
            temperature=args.temperature,
            top_p=args.top_p,
            threads=args.threads,
            guidance=guidance,
        )
        with_beat = native.generate(frames, bpm=bpm, first_beat=first_beat, **common)
        without = native.generate(frames, **common)
        for v, (a, b) in enumerate(zip(with_beat, without)):
            pa, pb = np.asarray(a.joint_positions()), np.asarray(b.joint_positions())
            shift = float(rng.uniform(0.0, 1.0)) * period
            period_a = dominant_period(pa, fps)
            runs.append(
                {
                    "bpm": bpm,
                    "genre": genre or "none",
                    "variation": v,
                    "first_beat_frame": first_beat,
                    "bas": clip_bas(pa, fps, bpm, first_beat / fps),
                    "no_beat_bas": clip_bas(pb, fps, bpm, first_beat / fps),
                    "random_phase_bas": clip_bas(pa, fps, bpm, first_beat / fps + shift),
                    "dominant_period_s": period_a,
                    "beat_period_s": period,
                    "follows_tempo": follows_tempo(period_a, bpm),
                    "no_beat_follows_tempo": follows_tempo(dominant_period(pb, fps), bpm),
                }
            )
    took = time.time() - t0
    real = []
    for c in corpus.split(split):
        beat = c.get("beat") or {}
        if not beat.get("has_beat"):
            continue
        pos = np.asarray(tok.decode(corpus.sequence(c)).joint_positions())
        r = real_take_bas(pos, fps, float(beat["bpm"]), rng)
        if r is not None:
            real.append({"clip": c["name"], "bpm": float(beat["bpm"]), **r})
    out = {
        "definition": "Bailando's BAS: mean over music beats of exp(-d^2 / (2 sigma^2)), d the "
        "distance to the nearest kinematic beat (local minimum of the smoothed joint speed, "
        "kinematic_beats.py)",
        "sigma_s": SIGMA_S,
        "guidance": guidance,
        "seconds": args.beat_seconds,
        "tempi_bpm": list(args.beat_tempi),
        "runs": runs,
        "generation_s": round(took, 1),
        "bas": _mean(r["bas"] for r in runs),
        "no_beat_bas": _mean(r["no_beat_bas"] for r in runs),
        "random_phase_bas": _mean(r["random_phase_bas"] for r in runs),
        "real": {
            "takes": len(real),
            "bas": _mean(r["bas"] for r in real),
            "random_phase_bas": _mean(r["random_phase_bas"] for r in real),
            "per_take": real,
            "rule": "phase fitted (kinematic_beats.fit_phase) on the first half, scored on "
            "the second",
        },
        "tempo_following": {
            "tolerance": TEMPO_TOLERANCE,
            "fraction": _mean(float(r["follows_tempo"]) for r in runs),
            "no_beat_fraction": _mean(float(r["no_beat_follows_tempo"]) for r in runs),
            "rule": "autocorrelation peak of the joint speed within "
            f"{PERIOD_RANGE_S[0]:g}-{PERIOD_RANGE_S[1]:g} s within 5% of P, 2P or P/2",
        },
    }
    bas_v, rnd = out["bas"], out["random_phase_bas"]
    out["bas_over_random_phase"] = bas_v / rnd if bas_v is not None and rnd else None
    log(
        f"beats (guidance {guidance}): {len(runs)} runs in {took:.0f} s, BAS "
        f"{_fmt(out['bas'])} (no beat {_fmt(out['no_beat_bas'])}, random phase "
        f"{_fmt(out['random_phase_bas'])}, real {_fmt(out['real']['bas'])}), tempo "
        f"followed {_fmt(out['tempo_following']['fraction'])}"
    )
    return out


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3f}"
