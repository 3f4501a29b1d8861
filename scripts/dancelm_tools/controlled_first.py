"""Controlled-first bits/frame (scripts/evaluate.py): how many bits the model needs for the
channels an animator leaves free when some joints are keyed and controlled (the demo's
arms), in the canonical channel order and with the controlled joints' channels first.

When joints are controlled, the add-on's sampler puts their channels first in each frame's
order (frame-level models), so every free channel is predicted knowing the controlled
joints of its own frame; in the canonical order a free channel sees only the channels
before it. Both orders score exactly the split's tokens the model's bits/frame scores, with
each clip's own conditioning and the native scorer's sliding windows: the canonical order
is that scoring itself (scoring.sequence_token_bits), the controlled-first order
frame_training.frame_sliding_bits with the order the native scorer builds for
`Model.score(first_joints=...)` / `dancelm score --first` (the controlled joints' channels
in channel order, then the rest; the tests check the two agree). Scoring the tokens rather
than a decoded clip keeps the figures on the same tokens: decoded root and pelvis channels
need not re-encode to the same bins (tests/python/native/test_sampler.py). For each order the report
splits bits/frame into the controlled channels'
and the uncontrolled channels' (separators: a frame model's cost nothing). By the chain
rule an exact model would give the same total in both orders; the uncontrolled figure with
the controlled joints first is the one that says how well the model fills in a body
around keyed arms.

A flat GPT predicts channels in the canonical order only: its controlled-first figures
are null with the reason.

Names to import: controlled_mask, check_joints, split_bits, controlled_first_report.
"""

from __future__ import annotations

import numpy as np

from dancelm_tools.corpus import DataError


def check_joints(tok, joints: list[str]) -> None:
    """A clear error for a joint that is not among the tokenizer's ('root' included)."""
    known = (["root"] if any(n.startswith("root.") for n in tok.channel_names) else []) + list(
        tok.joints
    )
    bad = [j for j in joints if j not in known]
    if bad or not joints:
        raise DataError(
            f"--first-joints: {', '.join(bad) or '(none given)'} not among the "
            f"model's joints ({', '.join(known)})"
        )


def controlled_mask(tok, joints: list[str]) -> np.ndarray:
    """(channels,) True for the channels of the controlled joints ('root': root.*)."""
    mask = np.zeros(tok.channels, dtype=bool)
    for j in joints:
        if j == "root":
            mask[[i for i, n in enumerate(tok.channel_names) if n.startswith("root.")]] = True
        else:
            mask[list(tok.joint_channels(j))] = True
    return mask


def split_bits(slot_totals: np.ndarray, mask: np.ndarray, frames: int) -> dict:
    """bits/frame of the controlled and the uncontrolled channels (and their sum) from
    per-slot totals (channels..., separator) over `frames` frames."""
    channels = slot_totals[: len(mask)]
    controlled = float(channels[mask].sum() / frames)
    uncontrolled = float(channels[~mask].sum() / frames)
    return {
        "uncontrolled_bits_per_frame": uncontrolled,
        "controlled_bits_per_frame": controlled,
        "bits_per_frame": float(slot_totals.sum() / frames),
    }


def controlled_first_report(
    model,
    corpus,
    clips: list[dict],
    joints: list[str],
    canonical_slot_totals: np.ndarray,
    frames: int,
    beats_of=None,
) -> dict:
    """The report (module notes). beats_of: clip -> its per-frame beats or None (the same
    beats as the canonical totals were scored with). canonical_slot_totals: the per-slot
    bit totals (channels..., separator) of the clips with their own conditioning over
    `frames` frames, as evaluate.model_slot_totals gives them for the model's bits/frame."""
    from dancelm_tools.frame_model import FrameLM, controlled_first_order
    from dancelm_tools.frame_training import frame_sliding_bits

    tok = corpus.tokenizer
    mask = controlled_mask(tok, joints)
    out = {
        "joints": list(joints),
        "controlled_channels": int(mask.sum()),
        "uncontrolled_channels": int((~mask).sum()),
        "conditions": "each clip's own",
        "frames": int(frames),
        "canonical": split_bits(canonical_slot_totals, mask, frames),
    }
    if not isinstance(model, FrameLM):
        out["controlled_first"] = None
        out["uncontrolled_gain_bits_per_frame"] = None
        out["reason"] = "a flat GPT predicts channels in the canonical order only"
        return out
    order = controlled_first_order(tok.channels, np.flatnonzero(mask).tolist())
    totals = np.zeros(tok.tokens_per_frame)  # the separator slot stays 0: implied
    scored = 0
    for clip in clips:
        bits = frame_sliding_bits(
            model,
            corpus.sequence(clip),
            tok.prefix_length,
            tok.channels,
            order=order,
            beats=beats_of(clip) if beats_of else None,
        )
        totals[: tok.channels] += bits.sum(axis=0)
        scored += len(bits)
    out["order"] = [tok.channel_names[c] for c in order]
    out["controlled_first"] = split_bits(totals, mask, scored)
    out["uncontrolled_gain_bits_per_frame"] = (
        out["canonical"]["uncontrolled_bits_per_frame"]
        - out["controlled_first"]["uncontrolled_bits_per_frame"]
    )
    return out
