"""Pictures of the one contact rule on real takes, to check it against what one sees:

    python scripts/plot_contact.py TAKE.bvh|TAKE.npz --start 4 --out docs/images/contact.png \\
        [--seconds 2] [--tiles 10]

Reads a CMU BVH (native reader) or an AIST++/AMASS npz (dancelm_tools.motion_readers), at
30 fps, and draws, from --start seconds on, --tiles stick figures side by side (seen from
the dancer's average side, the floor as a line), each foot's ankle-toe segment red while the
rule labels it planted and grey in the air; under them the feet's low-point heights over
the floor and the labels over the whole window (the tiles' frames marked).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import dancelm_native as dn
from dancelm_tools import motion_readers
from dancelm_tools.output_paths import write_via_temporary

BONES = [(j, p) for j, p in enumerate(dn.smpl_parents()) if p >= 0]
NAMES = dn.smpl_joint_names()
FEET = [
    (NAMES.index("left_ankle"), NAMES.index("left_foot")),
    (NAMES.index("right_ankle"), NAMES.index("right_foot")),
]


def read(path: str):
    if path.endswith(".bvh"):
        return dn.read_bvh(path).resample(30.0)
    return motion_readers.read_amass_npz(path).resample(30.0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="plot_contact.py")
    p.add_argument("take")
    p.add_argument("--out", required=True)
    p.add_argument("--start", type=float, default=0.0)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--tiles", type=int, default=10)
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    clip = read(args.take)
    floor = dn.clip_floor(clip)  # the whole take's floor, as the tokenizer sees it
    labels = np.asarray(dn.foot_contact(clip, floor))
    low = np.asarray(dn.foot_track(clip)[0]) - floor
    a = int(round(args.start * clip.fps))
    b = min(clip.frames, a + int(round(args.seconds * clip.fps)))
    if b - a < 2:
        raise SystemExit(f"plot_contact.py: {args.take}: no frames from {args.start:g} s")
    pos = np.asarray(clip.joint_positions())[a:b]
    # View from the side the dancer moves across most: project onto the horizontal axis of
    # largest spread; each tile is centred on its pelvis.
    horiz = pos[:, 0, [0, 2]] - pos[:, 0, [0, 2]].mean(axis=0)
    _, _, vt = np.linalg.svd(horiz, full_matrices=False)
    axis = np.array([vt[0][0], 0.0, vt[0][1]])
    tiles = np.linspace(0, b - a - 1, args.tiles).round().astype(int)

    fig = plt.figure(figsize=(1.3 * args.tiles, 4.6))
    grid = fig.add_gridspec(2, args.tiles, height_ratios=[3, 1.2])
    for i, t in enumerate(tiles):
        ax = fig.add_subplot(grid[0, i])
        x = (pos[t] - pos[t, 0]) @ axis
        y = pos[t, :, 1] - floor
        for j, q in BONES:
            ax.plot([x[j], x[q]], [y[j], y[q]], color="0.3", lw=1.5)
        for f, (ankle, toe) in enumerate(FEET):
            on = labels[a + t, f]
            ax.plot([x[ankle], x[toe]], [y[ankle], y[toe]], color="red" if on else "0.6", lw=3.5)
            if on:
                ax.plot(x[toe], y[toe], "o", color="red", ms=4)
        ax.axhline(0.0, color="saddlebrown", lw=1)
        ax.set_xlim(-0.7, 0.7)
        ax.set_ylim(-0.1, 1.9)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(f"{(a + t) / clip.fps:.2f} s", fontsize=7)
    ax = fig.add_subplot(grid[1, :])
    time = np.arange(a, b) / clip.fps
    for f, (name, colour) in enumerate((("left", "C0"), ("right", "C1"))):
        ax.plot(time, low[a:b, f], color=colour, label=f"{name} foot low point over the floor")
        ax.fill_between(
            time,
            -0.02 - 0.02 * f,
            -0.04 - 0.02 * f,
            where=labels[a:b, f] > 0,
            color=colour,
            step="mid",
            label=f"{name} planted",
        )
    for t in tiles:
        ax.axvline((a + t) / clip.fps, color="0.85", lw=0.8, zorder=0)
    rule = dn.CONTACT_RULE
    ax.axhline(rule["enter_height_m"], color="0.5", ls=":", lw=0.8)
    ax.axhline(rule["exit_height_m"], color="0.5", ls="--", lw=0.8)
    ax.set_ylim(-0.06, 0.4)
    ax.set_xlabel("seconds")
    ax.set_ylabel("m")
    ax.legend(fontsize=6, ncol=4, loc="upper right")
    fig.suptitle(
        f"{os.path.basename(args.take)}: feet red while the contact rule says planted "
        f"(floor {floor:.3f} m)",
        fontsize=9,
    )
    fig.tight_layout()
    with write_via_temporary(args.out) as tmp:
        fig.savefig(tmp, dpi=110)
    print(f"wrote {args.out}: frames {a}-{b - 1}, floor {floor:.3f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
