"""The paper's claims about its genres, as numbers (scripts/evaluate.py reports them on the
dances it generates per genre for the steering figure, beside the same numbers on the real
takes of each genre):

- House bends the knees: `knee_bend_deg`, the median knee flexion over both knees
  (motion_stats.knee_flexion: 0 for a straight leg).
- Waack circles the arms: `arm_circles_per_s`, how many full turns the wrists wind around
  their shoulders per second. In each 2 s window and for each arm, the wrist's direction
  from its shoulder is projected on the body's frontal plane (up and left, the left axis
  from the hips) and on its sagittal plane (up and forward); the net angle it winds in each
  plane, |sum of its signed steps| / 360 deg, counts circles, where a swing back and forth
  counts none (nor does a step where the arm points through the plane). Summed over the two
  planes and arms, averaged over windows, per second.
- Krump strikes downward: `downward_strike_m_s`, the 95th percentile over frames of the
  downward speed of the wrists and ankles (arm swings, chest pops and stomps come down
  hard; an average would cancel against the way back up).

The pass rule of each claim is the paper's ordering as the data shows it: in the data its
genre has a larger value than the mean of the other genres (checked, `holds_in_data`), and
it must in the generated dances too (`holds_generated`); `rank_generated` is its place
among the genres (1: the largest), beside `rank_data`.

Names to import: CLAIMS, clip_claims, real_clips_by_genre, claims_report, claims_lines.
"""

from __future__ import annotations

import numpy as np

from dancelm_tools.motion_stats import knee_flexion

PELVIS, LEFT_HIP, RIGHT_HIP = 0, 1, 2
SHOULDERS, WRISTS, ANKLES = (16, 17), (20, 21), (7, 8)
WINDOW_SECONDS = 2.0

# statistic -> (the genre it is claimed for, what the paper says)
CLAIMS = {
    "knee_bend_deg": ("house", "House bends the knees more than the other genres"),
    "arm_circles_per_s": ("waack", "Waack circles the arms more than the other genres"),
    "downward_strike_m_s": ("krump", "Krump strikes downward harder than the other genres"),
}


def knee_bend_deg(clip) -> float:
    return float(np.median(knee_flexion(clip)))


def _body_axes(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) left and forward unit axes in the horizontal plane, from the hips."""
    left = pos[:, LEFT_HIP] - pos[:, RIGHT_HIP]
    left[:, 1] = 0.0
    left /= np.maximum(np.linalg.norm(left, axis=-1, keepdims=True), 1e-9)
    up = np.array([0.0, 1.0, 0.0])
    forward = np.cross(left, up)
    return left, forward


# A step counts only where the arm's projection on the plane is at least this share of its
# length at both ends: an arm pointing through the plane has no direction in it.
MIN_PROJECTED_SHARE = 0.3


def _net_turns(a: np.ndarray, b: np.ndarray, length: np.ndarray) -> float:
    """Net turns of the 2D direction (a, b) over a window: |sum of signed angle steps| / 2pi."""
    angle = np.arctan2(b, a)
    steps = np.angle(np.exp(1j * np.diff(angle)))  # wrapped to (-pi, pi]
    seen = np.hypot(a, b) >= MIN_PROJECTED_SHARE * length
    steps = np.where(seen[1:] & seen[:-1], steps, 0.0)
    return float(abs(steps.sum()) / (2 * np.pi))


def arm_circles_per_s(pos: np.ndarray, fps: float) -> float:
    window = max(2, int(round(WINDOW_SECONDS * fps)))
    if len(pos) < window:
        return float("nan")
    left, forward = _body_axes(pos)
    turns = []
    for start in range(0, len(pos) - window + 1, window):
        s = slice(start, start + window)
        total = 0.0
        for shoulder, wrist in zip(SHOULDERS, WRISTS):
            d = pos[s, wrist] - pos[s, shoulder]
            up, length = d[:, 1], np.linalg.norm(d, axis=1)  # the world's up (Y)
            total += _net_turns(np.einsum("ij,ij->i", d, left[s]), up, length)
            total += _net_turns(np.einsum("ij,ij->i", d, forward[s]), up, length)
        turns.append(total / WINDOW_SECONDS)
    return float(np.mean(turns))


def downward_strike_m_s(pos: np.ndarray, fps: float) -> float:
    if len(pos) < 2:
        return float("nan")
    joints = list(WRISTS + ANKLES)
    down = -np.diff(pos[:, joints, 1], axis=0) * fps
    return float(np.percentile(np.maximum(down, 0.0), 95))


def clip_claims(clip) -> dict:
    """The three statistics of one clip."""
    pos = np.asarray(clip.joint_positions())
    return {
        "knee_bend_deg": knee_bend_deg(clip),
        "arm_circles_per_s": arm_circles_per_s(pos, clip.fps),
        "downward_strike_m_s": downward_strike_m_s(pos, clip.fps),
    }


def real_clips_by_genre(corpus, genres: list[str], per_genre: int = 12) -> dict:
    """genre -> decoded Clips of the corpus's train clips of that genre (AIST++ ones where it
    has them), at most `per_genre` of them, in corpus order."""
    tok = corpus.tokenizer
    out = {}
    for genre in genres:
        clips = [c for c in corpus.split("train") if c["conditions"].get("genre") == genre]
        clips = [c for c in clips if c.get("source") == "aistpp"] or clips
        if clips:
            out[genre] = [tok.decode(corpus.sequence(c)) for c in clips[:per_genre]]
    return out


def _per_genre(clips_by_genre: dict) -> dict:
    """genre -> statistic -> frame-weighted mean over its clips."""
    out = {}
    for genre, clips in clips_by_genre.items():
        rows = [(clip_claims(c), c.frames) for c in clips]
        out[genre] = {}
        for key in CLAIMS:
            v = np.array([r[key] for r, _ in rows], dtype=float)
            w = np.array([f for _, f in rows], dtype=float)
            ok = np.isfinite(v)
            out[genre][key] = float(np.average(v[ok], weights=w[ok])) if ok.any() else None
    return out


def _standing(values: dict, genre: str) -> tuple[bool | None, int | None]:
    """(the genre's value exceeds the other genres' mean, its rank: 1 = the largest)."""
    known = {g: v for g, v in values.items() if v is not None}
    if genre not in known or len(known) < 2:
        return None, None
    others = [v for g, v in known.items() if g != genre]
    order = sorted(known, key=lambda g: -known[g])
    return bool(known[genre] > np.mean(others)), order.index(genre) + 1


def claims_report(real_by_genre: dict, generated_by_genre: dict) -> dict:
    """Each claim on the real clips and on the generated ones of the same genres (dicts
    genre -> list of Clips); a claim whose genre is missing from either is skipped."""
    genres = sorted(set(real_by_genre) & set(generated_by_genre))
    real = _per_genre({g: real_by_genre[g] for g in genres})
    gen = _per_genre({g: generated_by_genre[g] for g in genres})
    out = {}
    for key, (genre, text) in CLAIMS.items():
        if genre not in genres:
            out[key] = {"claim": text, "skipped": f"no {genre} dances on both sides"}
            continue
        holds_data, rank_data = _standing({g: real[g][key] for g in genres}, genre)
        holds_gen, rank_gen = _standing({g: gen[g][key] for g in genres}, genre)
        out[key] = {
            "claim": text,
            "genre": genre,
            "real": {g: real[g][key] for g in genres},
            "generated": {g: gen[g][key] for g in genres},
            "holds_in_data": holds_data,
            "holds_generated": holds_gen,
            "rank_data": rank_data,
            "rank_generated": rank_gen,
            "passed": bool(holds_data and holds_gen),
        }
    return out


def claims_lines(report: dict) -> list[str]:
    """The claims as text (evaluate.py's summary)."""
    lines = []
    for key, c in report.items():
        if "skipped" in c:
            lines.append(f"  {c['claim']}: skipped ({c['skipped']})")
            continue
        genre = c["genre"]
        verdict = "passed" if c["passed"] else "missed"
        if not c["holds_in_data"]:
            verdict = "not in the data either"
        others_real = [v for g, v in c["real"].items() if g != genre and v is not None]
        others_gen = [v for g, v in c["generated"].items() if g != genre and v is not None]
        lines.append(
            f"  {c['claim']} ({key}): data {c['real'][genre]:.2f} against the others' "
            f"{np.mean(others_real):.2f} (rank {c['rank_data']}), generated "
            f"{c['generated'][genre]:.2f} against {np.mean(others_gen):.2f} "
            f"(rank {c['rank_generated']}): {verdict}"
        )
    return lines
