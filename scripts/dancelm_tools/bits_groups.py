"""Bits/frame of the scored split by group of clips (scripts/evaluate.py): by source (AIST++,
CMU), by AIST++ situation (the manifest's `situation` column: sBM, the basic routines whose
choreographies train shares, and sFM, the freestyle ones), and by genre; each for the model
(conditioned) and the linear baselines on the same frames, as all channels, the joint
channels alone (neither root nor contact) and the contact channels.

Names to import: read_situations, clip_groups, group_report, channel_parts.
"""

from __future__ import annotations

import csv
import os

import numpy as np


def read_situations(paths: list[str]) -> dict[str, str]:
    """take name (the manifest's `file` without .npz) -> situation, from AIST++ manifests
    (tab-separated with a header); a manifest that is not there is left out."""
    out = {}
    for path in paths:
        if not os.path.isfile(path):
            continue
        with open(path, encoding="utf-8", newline="") as f:
            rows = csv.DictReader(f, delimiter="\t")
            if "file" not in (rows.fieldnames or []) or "situation" not in rows.fieldnames:
                raise ValueError(f"{path}: an AIST++ manifest needs 'file' and 'situation'")
            for row in rows:
                out[os.path.splitext(row["file"])[0]] = row["situation"]
    return out


def clip_groups(clip: dict, situations: dict[str, str]) -> list[str]:
    """The groups a clip belongs to: source:S, situation:sBM/sFM (AIST++), genre:G."""
    source = clip.get("source") or clip["conditions"].get("source", "unknown")
    groups = [f"source:{source}"]
    take = clip.get("take", clip["name"])
    if take in situations:
        groups.append(f"situation:{situations[take]}")
    groups.append(f"genre:{clip['conditions'].get('genre', 'none')}")
    return groups


def channel_parts(tok) -> dict[str, np.ndarray]:
    """Masks over the channels: all, joints (neither root nor contact), contact, root."""
    names = tok.channel_names
    kind = np.array([n.split(".", 1)[0] for n in names])
    parts = {
        "all": np.ones(len(names), bool),
        "joints": (kind != "root") & (kind != "contact"),
        "root": kind == "root",
    }
    if np.any(kind == "contact"):
        parts["contact"] = kind == "contact"
    return parts


def _bpf(totals: np.ndarray, frames: int, parts: dict) -> dict:
    return {k: float(totals[m].sum() / frames) for k, m in parts.items()}


def group_report(tok, clips: list[dict], situations: dict, per_clip: dict) -> dict:
    """per_clip: name -> list of (channels,) bit totals, one per clip, in `clips` order,
    e.g. {"model": [...], "linear": [...]}. Returns group -> {clips, frames, name -> {all,
    joints, contact, root} bits/frame}."""
    parts = channel_parts(tok)
    members: dict[str, list[int]] = {}
    for i, c in enumerate(clips):
        for g in clip_groups(c, situations):
            members.setdefault(g, []).append(i)
    out = {}
    for g in sorted(members):
        idx = members[g]
        frames = int(sum(clips[i]["frames"] for i in idx))
        row = {"clips": len(idx), "frames": frames}
        for name, totals in per_clip.items():
            row[name] = _bpf(np.sum([totals[i] for i in idx], axis=0), frames, parts)
        out[g] = row
    return out
