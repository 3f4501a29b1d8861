"""Evaluates a dance model on a corpus split: bits/frame beside baselines, quantization
error, and statistics of generated motion against the data.

    evaluate.py MODEL CORPUS [--split val] [--json] [--out PREFIX] [--gen-seconds 20]
                [--gen-variations 2] [--long-seconds 60] [--no-generate] [--seed 0]

- Bits/frame of the split's clips under the model (PyTorch, with the native scorer's sliding
  windows: scoring.sliding_token_bits; identical to `dancelm score` on the same tokens),
  with each clip's conditioning tokens and with all of them `none`; total, per joint, and
  the separator's share (the model pays for separators with its full softmax; the
  baselines know the grammar and pay nothing for them).
- Baselines on the same tokens: uniform (channels x log2 bins); per-channel marginal
  histogram fitted on train (add-1/2); smoothed previous-frame model: each channel's bin
  given the previous frame's bin, counts from train smoothed towards the channel's
  histogram of bin changes, the smoothing weight picked from a grid by the split's own
  score (which can only flatter the baseline).
- Quantization error of the split (degrees, from the corpus index).
- Generation with the native sampler (dancelm_native.Model): per genre, --gen-variations
  dances of --gen-seconds; and one long unconditioned dance of --long-seconds whose joint
  speeds are checked per third against the data. Statistics against the split's data:
  mean joint angular speed ratio, freeze ratio, foot skating, jitter; genre separability:
  a nearest-centroid classifier fitted on the real train clips' 4 s windows labels the
  generated windows, scored against the genre they were conditioned on (chance = 1/genres).

Writes PREFIX.json and PREFIX.png (PREFIX defaults to MODEL without its suffix + "_eval").
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch

import dancelm_native
from model_file import read_model_file
from motion_stats import NearestCentroid, clip_stats, window_features
from prepare_data import Corpus, DataError
from scoring import bits_report, per_channel_bits, sliding_token_bits, with_conditions


# ----------------------------------------------------------------------------- baselines

def fit_marginal(train: list[np.ndarray], bins: int, alpha: float = 0.5) -> np.ndarray:
    """(channels, bins) log2 probabilities of each channel's bins on train."""
    channels = train[0].shape[1]
    counts = np.full((channels, bins), alpha)
    for fb in train:
        for c in range(channels):
            counts[c] += np.bincount(fb[:, c], minlength=bins)
    return np.log2(counts / counts.sum(axis=1, keepdims=True))


class PreviousFrame:
    """p(bin_t | bin_{t-1}) per channel: transition counts on train, smoothed towards the
    channel's distribution of bin changes: p = (n[a,b] + beta q(b-a)) / (n[a] + beta)."""

    def __init__(self, train: list[np.ndarray], bins: int):
        channels = train[0].shape[1]
        self.bins = bins
        self.counts = np.zeros((channels, bins, bins))
        delta = np.full((channels, 2 * bins - 1), 0.5)
        for fb in train:
            a, b = fb[:-1], fb[1:]
            for c in range(channels):
                np.add.at(self.counts[c], (a[:, c], b[:, c]), 1.0)
                delta[c] += np.bincount(b[:, c] - a[:, c] + bins - 1, minlength=2 * bins - 1)
        # q[c, a, b] = delta[c, b - a] renormalised over the bins reachable from a.
        idx = np.arange(bins)[None, :] - np.arange(bins)[:, None] + bins - 1  # [a, b]
        q = delta[:, idx]
        self.q = q / q.sum(axis=2, keepdims=True)
        self.row = self.counts.sum(axis=2, keepdims=True)

    def log2_table(self, beta: float) -> np.ndarray:
        return np.log2((self.counts + beta * self.q) / (self.row + beta))


def baseline_bits(fb_list: list[np.ndarray], marginal: np.ndarray, prev_table: np.ndarray):
    """(channel totals of the marginal model, of the previous-frame model, frames)."""
    channels = marginal.shape[0]
    cidx = np.arange(channels)
    tot_m = np.zeros(channels)
    tot_p = np.zeros(channels)
    frames = 0
    for fb in fb_list:
        lm = -marginal[cidx[None, :], fb]  # (T, C)
        tot_m += lm.sum(axis=0)
        tot_p += lm[0]  # the first frame has no previous frame
        if len(fb) > 1:
            tot_p += -prev_table[cidx[None, :], fb[:-1], fb[1:]].sum(axis=0)
        frames += len(fb)
    return tot_m, tot_p, frames


def with_separator(totals: np.ndarray) -> np.ndarray:
    return np.concatenate([totals, [0.0]])


# ----------------------------------------------------------------------------- evaluation

def model_bits(model, corpus: Corpus, clips: list[dict], conditioned: bool, device) -> dict:
    tok = corpus.tokenizer
    none_prefix = np.asarray(tok.prefix({}), dtype=np.int64)
    totals = np.zeros(tok.tokens_per_frame)
    frames = 0
    for clip in clips:
        seq = corpus.sequence(clip)
        if not conditioned:
            seq = with_conditions(seq, none_prefix)
        bits = sliding_token_bits(model, seq, tok.prefix_length, tok.tokens_per_frame, device)
        totals += per_channel_bits(bits, tok.tokens_per_frame)
        frames += len(bits) // tok.tokens_per_frame
    return bits_report(tok, totals, frames)


def quantization_of(clips: list[dict]) -> dict:
    q = [c["quantization"] for c in clips if "quantization" in c]
    if not q:
        return {}
    w = np.array([c["frames"] for c in clips if "quantization" in c], dtype=float)
    joints = list(q[0]["per_joint_mean_abs_error_deg"])
    return {
        "mean_abs_error_deg": float(np.average([x["mean_abs_error_deg"] for x in q], weights=w)),
        "max_abs_error_deg": float(max(x["max_abs_error_deg"] for x in q)),
        "max_abs_in_range_error_deg": float(max(x["max_abs_in_range_error_deg"] for x in q)),
        "clamped_fraction": float(np.average([x["clamped_fraction"] for x in q], weights=w)),
        "per_joint_mean_abs_error_deg": {
            j: float(np.average([x["per_joint_mean_abs_error_deg"][j] for x in q], weights=w))
            for j in joints},
        "per_joint_max_abs_error_deg": {
            j: float(max(x["per_joint_max_abs_error_deg"][j] for x in q)) for j in joints},
    }


def kept_joint_indices(tok) -> list[int]:
    names = dancelm_native.smpl_joint_names()
    return [names.index(j) for j in tok.joints]


def mean_stats(clips, joints) -> dict:
    stats = [clip_stats(c, joints) for c in clips]
    w = np.array([s["frames"] for s in stats], dtype=float)
    out = {}
    for key in ("angular_speed_deg_s", "freeze_ratio", "foot_skating_m_s", "jitter_m_s3"):
        v = np.array([s[key] for s in stats])
        ok = np.isfinite(v)
        out[key] = float(np.average(v[ok], weights=w[ok])) if ok.any() else float("nan")
    out["frames"] = int(w.sum())
    return out


def generation_stats(native, corpus: Corpus, split: str, args, log) -> dict:
    tok = corpus.tokenizer
    joints = kept_joint_indices(tok)
    fps = tok.fps
    data_clips = [tok.decode(corpus.sequence(c)) for c in corpus.split(split)]
    train_clips = corpus.split("train")
    data = mean_stats(data_clips, joints)
    out = {"data": data}

    # One long unconditioned dance: does it freeze or blow up as it goes on?
    t0 = time.time()
    n_long = int(round(args.long_seconds * fps))
    long_clip = native.generate(n_long, {}, seed=args.seed, temperature=args.temperature,
                                top_p=args.top_p, threads=args.threads)[0]
    long_s = time.time() - t0
    thirds = []
    for i in range(3):
        part = long_clip.slice(i * n_long // 3, (i + 1) * n_long // 3)
        s = clip_stats(part, joints)
        s["angular_speed_ratio"] = s["angular_speed_deg_s"] / data["angular_speed_deg_s"]
        thirds.append(s)
    out["long"] = {"seconds": args.long_seconds, "conditions": "none",
                   "generation_s": round(long_s, 1),
                   "frames_per_s": round(n_long / long_s, 1),
                   "overall": clip_stats(long_clip, joints), "thirds": thirds,
                   "speed_within_factor_2": bool(all(0.5 <= t["angular_speed_ratio"] <= 2.0
                                                     for t in thirds))}
    out["long"]["overall"]["angular_speed_ratio"] = (
        out["long"]["overall"]["angular_speed_deg_s"] / data["angular_speed_deg_s"])
    out["long_speed_trace"] = _speed_trace(long_clip, joints)
    log(f"generated {args.long_seconds:g} s unconditioned in {long_s:.0f} s")

    # Per genre.
    genres = [g for g in tok.conditions["genre"] if g != "none"]
    train_genres = {c["conditions"]["genre"] for c in train_clips}
    genres = [g for g in genres if g in train_genres]
    n_gen = int(round(args.gen_seconds * fps))
    per_genre, gen_feats, gen_labels = {}, [], []
    for g in genres:
        clips = native.generate(n_gen, {"genre": g}, seed=args.seed + 1,
                                variations=args.gen_variations, temperature=args.temperature,
                                top_p=args.top_p, threads=args.threads)
        per_genre[g] = mean_stats(clips, joints)
        for c in clips:
            f = window_features(c, joints, args.window_seconds)
            gen_feats.append(f)
            gen_labels += [g] * len(f)
        log(f"generated {args.gen_variations} x {args.gen_seconds:g} s of genre {g}")
    if not per_genre:  # no genre tokens: unconditioned dances stand for the model
        per_genre_free = native.generate(n_gen, {}, seed=args.seed + 2,
                                         variations=args.gen_variations, threads=args.threads)
        summary = mean_stats(per_genre_free, joints)
    else:
        summary = _weighted(per_genre)
    out["generated"] = summary
    out["per_genre"] = per_genre
    out["ratios"] = {
        "angular_speed": summary["angular_speed_deg_s"] / data["angular_speed_deg_s"],
        "foot_skating": summary["foot_skating_m_s"] / data["foot_skating_m_s"],
        "jitter": summary["jitter_m_s3"] / data["jitter_m_s3"],
        "freeze_ratio_generated": summary["freeze_ratio"],
        "freeze_ratio_data": data["freeze_ratio"],
    }

    # Genre separability: a classifier fitted on real train windows labels generated ones.
    tf, tl = [], []
    if len(genres) >= 2:
        for c in train_clips:
            f = window_features(tok.decode(corpus.sequence(c)), joints, args.window_seconds)
            tf.append(f)
            tl += [c["conditions"]["genre"]] * len(f)
    if len(genres) < 2:
        out["genre_separability"] = {"skipped": f"fewer than two genres in train ({genres})"}
    elif len(set(tl)) < 2 or not sum(map(len, gen_feats)):
        out["genre_separability"] = {
            "skipped": f"clips too short for {args.window_seconds:g} s windows"}
    else:
        clf = NearestCentroid().fit(np.concatenate(tf), tl)
        pred = clf.predict(np.concatenate(gen_feats))
        acc = float(np.mean([p == l for p, l in zip(pred, gen_labels)]))
        vf, vl = [], []
        for c in corpus.split(split):
            if c["conditions"]["genre"] in genres:
                f = window_features(tok.decode(corpus.sequence(c)), joints, args.window_seconds)
                vf.append(f)
                vl += [c["conditions"]["genre"]] * len(f)
        val_acc = (float(np.mean([p == l for p, l in zip(clf.predict(np.concatenate(vf)), vl)]))
                   if vf and sum(map(len, vf)) else None)
        confusion = {g: {h: int(sum(1 for p, l in zip(pred, gen_labels) if l == g and p == h))
                         for h in clf.labels} for g in genres}
        out["genre_separability"] = {
            "classifier": f"nearest centroid on {args.window_seconds:g} s window features, "
                          "fitted on real train clips",
            "genres": genres, "windows": len(gen_labels),
            "accuracy_on_generated": acc, "chance": 1.0 / len(clf.labels),
            "accuracy_on_real_split": val_acc, "confusion": confusion}
    return out


def _weighted(per_genre: dict) -> dict:
    w = np.array([s["frames"] for s in per_genre.values()], dtype=float)
    out = {}
    for key in ("angular_speed_deg_s", "freeze_ratio", "foot_skating_m_s", "jitter_m_s3"):
        v = np.array([s[key] for s in per_genre.values()])
        ok = np.isfinite(v)
        out[key] = float(np.average(v[ok], weights=w[ok])) if ok.any() else float("nan")
    out["frames"] = int(w.sum())
    return out


def _speed_trace(clip, joints, seconds: float = 1.0) -> list[float]:
    from motion_stats import angular_speed
    s = angular_speed(clip, joints).mean(axis=1)
    w = max(1, int(round(seconds * clip.fps)))
    return [float(s[a:a + w].mean()) for a in range(0, len(s) - w + 1, w)]


def evaluate(model_path: str, corpus_dir: str, split: str, args, log=print) -> dict:
    corpus = Corpus(corpus_dir)
    tok = corpus.tokenizer
    model, meta = read_model_file(model_path)
    if meta["tokenizer_spec"] != json.loads(corpus.spec_json):
        raise DataError(f"{model_path}: its tokenizer spec differs from the corpus's "
                        f"({corpus_dir}/tokenizer.json): the tokens would not mean the same")
    clips = corpus.split(split)
    if not clips:
        raise DataError(f"{corpus_dir}: no clips in split '{split}'")
    train = corpus.split("train")
    if not train:
        raise DataError(f"{corpus_dir}: no train clips to fit the baselines on")
    torch.set_num_threads(args.threads or os.cpu_count() or 1)
    device = "cpu"

    t0 = time.time()
    result = {"model": os.path.abspath(model_path), "corpus": os.path.abspath(corpus_dir),
              "split": split, "clips": len(clips), "frames": sum(c["frames"] for c in clips),
              "parameters": model.num_params(), "provenance": meta["provenance"]}
    result["model_conditioned"] = model_bits(model, corpus, clips, True, device)
    result["model_unconditioned"] = model_bits(model, corpus, clips, False, device)
    log(f"model scored in {time.time() - t0:.0f} s")

    bins = tok.bins
    train_fb = [corpus.frame_bins(c) for c in train]
    split_fb = [corpus.frame_bins(c) for c in clips]
    marginal = fit_marginal(train_fb, bins)
    prev = PreviousFrame(train_fb, bins)
    best = None
    grid = {}
    for beta in (0.25, 1.0, 4.0, 16.0, 64.0, 256.0):
        tot_m, tot_p, frames = baseline_bits(split_fb, marginal, prev.log2_table(beta))
        grid[beta] = float(tot_p.sum() / frames)
        if best is None or grid[beta] < grid[best[0]]:
            best = (beta, tot_p)
    tot_m, _, frames = baseline_bits(split_fb, marginal, prev.log2_table(best[0]))
    uniform = np.full(tok.channels, math.log2(bins))
    result["baselines"] = {
        "uniform": bits_report(tok, with_separator(uniform * frames), frames),
        "marginal": bits_report(tok, with_separator(tot_m), frames),
        "previous_frame": {**bits_report(tok, with_separator(best[1]), frames),
                           "beta": best[0], "beta_grid": grid},
    }
    best_name = min(result["baselines"], key=lambda k: result["baselines"][k]["bits_per_frame"])
    best_bpf = result["baselines"][best_name]["bits_per_frame"]
    mb = result["model_conditioned"]["bits_per_frame"]
    result["best_baseline"] = {"name": best_name, "bits_per_frame": best_bpf,
                               "model_margin_bits": best_bpf - mb,
                               "model_relative": mb / best_bpf}
    result["quantization"] = quantization_of(clips)

    if not args.no_generate:
        native = dancelm_native.Model.load(model_path)
        result["generation"] = generation_stats(native, corpus, split, args, log)
    result["evaluation_s"] = round(time.time() - t0, 1)
    return result


# ----------------------------------------------------------------------------- output

def summary_lines(r: dict) -> list[str]:
    lines = [f"{r['split']}: {r['clips']} clips, {r['frames']} frames; model "
             f"{r['parameters']:,} parameters",
             f"{'':28s}{'bits/frame':>12s}"]
    rows = [("model (conditioned)", r["model_conditioned"]),
            ("model (unconditioned)", r["model_unconditioned"])]
    rows += [(f"baseline: {k}", v) for k, v in r["baselines"].items()]
    for name, rep in rows:
        lines.append(f"{name:28s}{rep['bits_per_frame']:12.1f}")
    b = r["best_baseline"]
    verdict = "better" if b["model_margin_bits"] > 0 else "WORSE"
    lines.append(f"model vs best baseline ({b['name']}): {verdict} by "
                 f"{abs(b['model_margin_bits']):.1f} bits/frame "
                 f"({100 * abs(1 - b['model_relative']):.1f}%)")
    pj_m = r["model_conditioned"]["per_joint_bits_per_frame"]
    pj_b = r["baselines"]["previous_frame"]["per_joint_bits_per_frame"]
    lines.append(f"{'joint':16s}{'model':>9s}{'prev-frame':>12s}")
    for j in pj_m:
        lines.append(f"{j:16s}{pj_m[j]:9.2f}{pj_b[j]:12.2f}")
    q = r.get("quantization")
    if q:
        lines.append(f"quantization: mean {q['mean_abs_error_deg']:.3f} deg, max "
                     f"{q['max_abs_error_deg']:.2f} deg (in range "
                     f"{q['max_abs_in_range_error_deg']:.3f}), clamped "
                     f"{100 * q['clamped_fraction']:.2f}%")
    g = r.get("generation")
    if g:
        lines.append(f"generated vs data: angular speed ratio {g['ratios']['angular_speed']:.2f}, "
                     f"freeze {g['ratios']['freeze_ratio_generated']:.2f} (data "
                     f"{g['ratios']['freeze_ratio_data']:.2f}), foot skating ratio "
                     f"{g['ratios']['foot_skating']:.2f}, jitter ratio {g['ratios']['jitter']:.2f}")
        lg = g["long"]
        lines.append(f"{lg['seconds']:g} s dance: speed ratio by thirds "
                     + ", ".join(f"{t['angular_speed_ratio']:.2f}" for t in lg["thirds"])
                     + f"; freeze {lg['overall']['freeze_ratio']:.2f}; "
                       f"{lg['frames_per_s']:.0f} frames/s")
        gs = g.get("genre_separability")
        if gs and "skipped" in gs:
            lines.append(f"genre separability: skipped ({gs['skipped']})")
        elif gs:
            real = gs["accuracy_on_real_split"]
            real_text = "" if real is None else f", real {r['split']} windows {100 * real:.0f}%"
            lines.append(f"genre separability: {100 * gs['accuracy_on_generated']:.0f}% of "
                         f"{gs['windows']} generated windows classed as their conditioned genre "
                         f"(chance {100 * gs['chance']:.0f}%{real_text})")
    return lines


def plot(r: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = r.get("generation")
    fig, axes = plt.subplots(1, 3 if g else 2, figsize=(16 if g else 11, 4.5))
    names = ["model\n(cond.)", "model\n(uncond.)"] + [k.replace("_", "\n") for k in r["baselines"]]
    vals = [r["model_conditioned"]["bits_per_frame"], r["model_unconditioned"]["bits_per_frame"]]
    vals += [v["bits_per_frame"] for v in r["baselines"].values()]
    ax = axes[0]
    ax.bar(names, vals, color=["C0", "C0", "C7", "C7", "C7"])
    for i, v in enumerate(vals):
        ax.text(i, v, f"{v:.0f}", ha="center", va="bottom")
    ax.set_ylabel("bits / frame")
    ax.set_title(f"{r['split']} split ({r['frames']} frames)")
    ax = axes[1]
    pj_m = r["model_conditioned"]["per_joint_bits_per_frame"]
    pj_b = r["baselines"]["previous_frame"]["per_joint_bits_per_frame"]
    xs = np.arange(len(pj_m))
    ax.bar(xs - 0.2, list(pj_m.values()), 0.4, label="model")
    ax.bar(xs + 0.2, [pj_b[j] for j in pj_m], 0.4, label="previous frame", color="C7")
    ax.set_xticks(xs, list(pj_m), rotation=60, ha="right")
    ax.set_ylabel("bits / frame")
    ax.set_title("per joint")
    ax.legend()
    if g:
        ax = axes[2]
        trace = g["long_speed_trace"]
        ax.plot(np.arange(len(trace)), trace, label="generated (unconditioned)")
        d = g["data"]["angular_speed_deg_s"]
        ax.axhline(d, color="k", ls="--", label="data mean")
        ax.axhspan(d / 2, d * 2, color="green", alpha=0.08, label="x0.5 .. x2")
        ax.set_xlabel("seconds")
        ax.set_ylabel("mean joint angular speed (deg/s)")
        ax.set_title(f"{g['long']['seconds']:g} s generation")
        ax.legend()
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.splitlines()[1:]))
    p.add_argument("model")
    p.add_argument("corpus")
    p.add_argument("--split", default="val", choices=["train", "val", "test"])
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--out", help="prefix of the .json and .png written")
    p.add_argument("--gen-seconds", type=float, default=20.0)
    p.add_argument("--gen-variations", type=int, default=2)
    p.add_argument("--long-seconds", type=float, default=60.0)
    p.add_argument("--window-seconds", type=float, default=4.0,
                   help="window of the genre features")
    p.add_argument("--no-generate", action="store_true")
    p.add_argument("--temperature", type=float, default=1.0)
    p.add_argument("--top-p", type=float, default=1.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0)
    args = p.parse_args(argv)
    log = (lambda s: print(s, file=sys.stderr))
    try:
        r = evaluate(args.model, args.corpus, args.split, args, log)
    except (DataError, ValueError, OSError) as e:
        print(f"evaluate: {e}", file=sys.stderr)
        return 2
    prefix = args.out or os.path.splitext(args.model)[0] + "_eval"
    with open(prefix + ".json.tmp", "w", encoding="utf-8") as f:
        json.dump(r, f, indent=1)
    os.replace(prefix + ".json.tmp", prefix + ".json")
    plot(r, prefix + ".png")
    if args.json:
        print(json.dumps(r))
    else:
        print("\n".join(summary_lines(r)))
    log(f"wrote {prefix}.json and {prefix}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
