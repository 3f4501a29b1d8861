"""Genre steering (scripts/evaluate.py): does a conditioning value make the generated motion
look like the data of that value?

A classifier of motion windows (motion_stats.steering_features: `seconds`-long windows;
motion_stats.ShrinkageLDA, equal priors) is fitted on the real train clips of the values
tested (windows every second, so the few clips of a rare value give enough of them) and
labels non-overlapping windows of motion generated with each value; the accuracy for a
value is the fraction of its generated windows labelled with it, the overall accuracy the
mean over values (chance = 1 / values).

How well the classifier itself separates real motion, on windows it was not fitted on:
- accuracy_on_real_split: the scored split's own windows (of the values tested);
- cross_validation.blocked: every train clip cut into `folds` contiguous blocks; fold f is
  fitted on the windows lying wholly outside block f of every clip and tested on the
  non-overlapping windows inside it (new stretches of the same takes);
- cross_validation.by_take: takes (motion_stats.take_of: a CMU stem's subject_take, e.g.
  05_20 for both conversions of that take; otherwise the clip name) dealt in turn into
  up to `take_folds` folds per value; a value with a single take cannot be recognised
  there (its `takes` count says so).
Both report the mean per-value accuracy (balanced) beside the plain one.

Names to import: real_windows, cross_validate, generate_per_value, steering_report.
"""

from __future__ import annotations

import time

import numpy as np

from dancelm_tools.motion_stats import ShrinkageLDA, steering_features, take_of

TRAIN_STRIDE_SECONDS = 1.0


def real_windows(
    tok,
    decoded: list,
    labels: list[str],
    seconds: float,
    stride: float | None = None,
    blocks: tuple[int, int] | None = None,
    inside: bool = True,
):
    """Feature rows of decoded clips. With blocks=(f, folds), only windows wholly inside
    (inside=True) or wholly outside (False) block f of each clip."""
    rows, out_labels = [], []
    for clip, label in zip(decoded, labels):
        spans = [(0, clip.frames)]
        if blocks is not None:
            f, folds = blocks
            edges = [clip.frames * i // folds for i in range(folds + 1)]
            spans = (
                [(edges[f], edges[f + 1])]
                if inside
                else [(edges[i], edges[i + 1]) for i in range(folds) if i != f]
            )
            # Outside block f, a window may span neighbouring blocks that are both outside.
            if not inside:
                spans = _merge(spans)
        for a, b in spans:
            x = steering_features(clip, tok, seconds, stride, start=a, stop=b)
            rows.append(x)
            out_labels += [label] * len(x)
    width = rows[0].shape[1] if rows else 0
    return (np.concatenate(rows) if rows else np.zeros((0, width))), out_labels


def _merge(spans):
    out = []
    for a, b in spans:
        if out and out[-1][1] == a:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def _scores(pred: list[str], truth: list[str], values: list[str]) -> dict:
    pred, truth = np.array(pred), np.array(truth)
    per = {
        v: (float(np.mean(pred[truth == v] == v)) if np.any(truth == v) else None) for v in values
    }
    known = [a for a in per.values() if a is not None]
    return {
        "accuracy": float(np.mean(pred == truth)) if len(truth) else None,
        "balanced_accuracy": float(np.mean(known)) if known else None,
        "per_value": per,
        "windows": {v: int(np.sum(truth == v)) for v in values},
    }


def cross_validate(
    tok,
    decoded: list,
    labels: list[str],
    takes: list[str],
    values: list[str],
    seconds: float,
    folds: int = 2,
    take_folds: int = 4,
) -> dict:
    """Blocked and by-take cross-validation of the classifier on real clips."""
    preds, truth = [], []
    for f in range(folds):
        xt, lt = real_windows(
            tok, decoded, labels, seconds, TRAIN_STRIDE_SECONDS, (f, folds), inside=False
        )
        xh, lh = real_windows(tok, decoded, labels, seconds, None, (f, folds), inside=True)
        if len(set(lt)) < 2 or not len(xh):
            continue
        preds += ShrinkageLDA().fit(xt, lt).predict(xh)
        truth += lh
    blocked = {"folds": folds, **_scores(preds, truth, values)}

    fold_of, n_takes = {}, {}
    for v in values:
        vt = sorted({t for t, lab in zip(takes, labels) if lab == v})
        n_takes[v] = len(vt)
        for i, t in enumerate(vt):
            fold_of[t] = i % min(take_folds, len(vt))
    k = max(fold_of.values(), default=0) + 1
    preds, truth = [], []
    for f in range(k):
        fit = [i for i, t in enumerate(takes) if fold_of[t] != f]
        held = [i for i, t in enumerate(takes) if fold_of[t] == f]
        xt, lt = real_windows(
            tok, [decoded[i] for i in fit], [labels[i] for i in fit], seconds, TRAIN_STRIDE_SECONDS
        )
        xh, lh = real_windows(tok, [decoded[i] for i in held], [labels[i] for i in held], seconds)
        if len(set(lt)) < 2 or not len(xh):
            continue
        preds += ShrinkageLDA().fit(xt, lt).predict(xh)
        truth += lh
    by_take = {"folds": k, "takes": n_takes, **_scores(preds, truth, values)}
    return {"blocked": blocked, "by_take": by_take}


def generate_per_value(
    native,
    group: str,
    values: list[str],
    frames: int,
    variations: int,
    args,
    log=print,
    guidance: float | None = None,
) -> dict:
    """value -> list of generated Clips (one batched, seeded generation per value, the other
    groups `none`; guidance None: the model's recommended scale)."""
    out = {}
    for v in values:
        t0 = time.time()
        out[v] = native.generate(
            frames,
            {group: v},
            seed=args.seed + 1,
            variations=variations,
            temperature=args.temperature,
            top_p=args.top_p,
            threads=args.threads,
            guidance=guidance,
        )
        log(
            f"generated {variations} x {frames} frames of {group} {v} (guidance {guidance}) "
            f"in {time.time() - t0:.0f} s"
        )
    return out


def steering_report(
    corpus,
    split: str,
    group: str,
    values: list[str],
    generated: dict,
    seconds: float,
    folds: int = 2,
) -> dict:
    """The classifier on real train windows, its accuracy on real held-out windows, and
    on the generated windows of each value (module notes)."""
    real = _real_part(corpus, split, group, values, seconds, folds)
    tok, clf = corpus.tokenizer, real["clf"]

    gen_x, gen_lab = [], []
    for v, clips in generated.items():
        for c in clips:
            f = steering_features(c, tok, seconds)
            gen_x.append(f)
            gen_lab += [v] * len(f)
    if not gen_lab:
        raise ValueError(f"genre steering: generated clips shorter than one {seconds:g} s window")
    pred = clf.predict(np.concatenate(gen_x))
    gen = _scores(pred, gen_lab, values)

    confusion = {
        v: {w: int(sum(1 for p, t in zip(pred, gen_lab) if t == v and p == w)) for w in values}
        for v in values
    }
    return {
        "classifier": real["description"],
        "group": group,
        "values": values,
        "chance": 1.0 / len(values),
        "windows": len(gen_lab),
        "accuracy_on_generated": gen["balanced_accuracy"],
        "per_value_accuracy_on_generated": gen["per_value"],
        "confusion": confusion,
        "accuracy_on_real_split": real["real_split"]["accuracy"] if real["real_split"] else None,
        "real_split": real["real_split"],
        "cross_validation": real["cross_validation"],
    }


# The classifier and its scores on real windows depend on the corpus and the values only:
# fitted once per evaluation, whatever the guidance scales of the generated windows.
_REAL_PARTS: dict = {}


def _real_part(corpus, split: str, group: str, values: list[str], seconds: float, folds: int):
    key = (id(corpus), corpus.folder, split, group, tuple(values), seconds, folds)
    if key in _REAL_PARTS:
        return _REAL_PARTS[key]
    tok = corpus.tokenizer
    train = [c for c in corpus.split("train") if c["conditions"].get(group) in values]
    decoded = [tok.decode(corpus.sequence(c)) for c in train]
    labels = [c["conditions"][group] for c in train]
    x, lab = real_windows(tok, decoded, labels, seconds, TRAIN_STRIDE_SECONDS)
    missing = [v for v in values if v not in lab]
    if missing:
        raise ValueError(
            f"genre steering: no {seconds:g} s window of {group} {missing} in the "
            f"train clips; values with train windows: {sorted(set(lab))}"
        )
    clf = ShrinkageLDA().fit(x, lab)
    held = [c for c in corpus.split(split) if c["conditions"].get(group) in values]
    real_split = None
    if held:
        xh, lh = real_windows(
            tok,
            [tok.decode(corpus.sequence(c)) for c in held],
            [c["conditions"][group] for c in held],
            seconds,
        )
        if len(xh):
            real_split = _scores(clf.predict(xh), lh, values)
    part = {
        "clf": clf,
        "description": f"shrinkage LDA (shrink {clf.shrink:g}, equal priors) on {seconds:g} s "
        f"window features (motion_stats.steering_features), fitted on "
        f"{len(lab)} windows of {len(train)} real train clips",
        "real_split": real_split,
        "cross_validation": cross_validate(
            tok, decoded, labels, [take_of(c) for c in train], values, seconds, folds
        ),
    }
    _REAL_PARTS.clear()  # one corpus at a time
    _REAL_PARTS[key] = part
    return part
