"""Plots the kinematic beats of a few AIST++ takes against their fitted beat grid
(scripts/dancelm_tools/kinematic_beats.py), and the fit of every take of the manifest.

    plot_kinematic_beats.py [--manifest ../shared/data/aistpp_manifest.tsv]
                            [--takes STEM,...] [--seconds 8] [--out docs/images/kinematic_beats.png]

Per take: the smoothed joint speed, its local minima (the kinematic beats, dot size by
prominence) and the fitted grid (vertical lines), titled with the tempo, the fit (z-score)
and whether it is used. The last panel: the fit of all takes, with the threshold. Prints the
fit's quantiles and how many takes are "no beat".
"""

from __future__ import annotations

import argparse
import csv
import os
import sys

import numpy as np

from dancelm_tools import REPO
from dancelm_tools import kinematic_beats as kb
from dancelm_tools.motion_readers import read_amass_npz
from dancelm_tools.output_paths import write_via_temporary

DEFAULT_TAKES = (
    "gBR_sBM_cAll_d04_mBR1_ch01",
    "gHO_sFM_cAll_d19_mHO3_ch04",
    "gKR_sBM_cAll_d28_mKR1_ch01",
    "gWA_sFM_cAll_d27_mWA4_ch19",
)


def take_fit(folder: str, row: dict):
    clip = read_amass_npz(os.path.join(folder, row["file"]))
    positions = np.asarray(clip.joint_positions())
    speed = kb.joint_speed(positions, clip.fps)
    return clip.fps, speed, kb.take_beats(positions, clip.fps, float(row["bpm"]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--manifest",
        default=os.path.join(REPO, "..", "shared", "data", "aistpp_manifest.tsv"),
    )
    p.add_argument("--takes", default=",".join(DEFAULT_TAKES))
    p.add_argument("--seconds", type=float, default=8.0, help="seconds of each take shown")
    p.add_argument("--out", default=os.path.join(REPO, "docs", "images", "kinematic_beats.png"))
    args = p.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(args.manifest, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    folder = os.path.join(os.path.dirname(os.path.abspath(args.manifest)), "aistpp")
    by_stem = {r["file"][: -len(".npz")]: r for r in rows}
    takes = [t for t in args.takes.split(",") if t]
    unknown = [t for t in takes if t not in by_stem]
    if unknown:
        print(f"plot_kinematic_beats: not in {args.manifest}: {unknown}", file=sys.stderr)
        return 2

    fits = []
    for row in rows:
        fits.append(take_fit(folder, row)[2].fit)
    fits = np.array(fits)
    no_beat = int(np.sum(~(fits >= kb.FIT_THRESHOLD)))
    q = np.nanpercentile(fits, [5, 25, 50, 75, 95])
    print(
        f"{len(rows)} takes: fit quantiles 5/25/50/75/95% "
        + " / ".join(f"{v:.2f}" for v in q)
        + f"; {no_beat} no beat (fit < {kb.FIT_THRESHOLD:g})"
    )
    for situation in ("sBM", "sFM"):
        mask = np.array([r["situation"] == situation for r in rows])
        print(
            f"  {situation}: {mask.sum()} takes, median fit {np.nanmedian(fits[mask]):.2f}, "
            f"{int(np.sum(~(fits[mask] >= kb.FIT_THRESHOLD)))} no beat"
        )

    fig, axes = plt.subplots(len(takes) + 1, 1, figsize=(11, 2.3 * (len(takes) + 1)))
    for ax, stem in zip(axes, takes):
        row = by_stem[stem]
        fps, speed, beats = take_fit(folder, row)
        t = (np.arange(len(speed)) + 0.5) / fps
        shown = t <= args.seconds
        ax.plot(t[shown], speed[shown], color="0.2", lw=1)
        times, prominence = kb.kinematic_beats(speed, fps)
        sel = times <= args.seconds
        ax.scatter(
            times[sel],
            np.interp(times[sel], t, speed),
            s=8 + 60 * prominence[sel] / max(prominence.max(), 1e-9),
            color="tab:red",
            zorder=3,
            label="kinematic beats",
        )
        period = 60.0 / beats.bpm
        for k in np.arange(0, args.seconds / period + 1):
            x = beats.first_beat_s + k * period
            if x <= args.seconds:
                ax.axvline(x, color="tab:blue" if beats.has_beat else "0.6", lw=0.8, ls="--")
        used = "used" if beats.has_beat else "no beat"
        ax.set_title(
            f"{stem}: {beats.bpm:g} BPM, fit {beats.fit:.1f} ({used})", fontsize=9, loc="left"
        )
        ax.set_ylabel("speed m/s", fontsize=8)
        ax.set_xlim(0, args.seconds)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[len(takes) - 1].set_xlabel("seconds (dashed: the fitted beat grid)", fontsize=8)
    ax = axes[-1]
    ax.hist(fits[np.isfinite(fits)], bins=60, color="0.4")
    ax.axvline(kb.FIT_THRESHOLD, color="tab:red", lw=1)
    ax.set_title(
        f"fit (z-score against wrong tempi) of all {len(rows)} takes; "
        f"threshold {kb.FIT_THRESHOLD:g}: {no_beat} no beat",
        fontsize=9,
        loc="left",
    )
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with write_via_temporary(args.out) as tmp:
        fig.savefig(tmp, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
