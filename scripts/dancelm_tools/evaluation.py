"""Evaluation of a dance model on a corpus split (the logic behind scripts/evaluate.py,
whose help and docs/TRAINING.md section 3 say what each figure is and how it is computed):
evaluate() returns the report, summary_lines() its text, write_results() its .json and
.png; the baselines (fit_marginal, PreviousFrame, baseline_bits) are importable.
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np
import torch

import dancelm_native
from dancelm_tools.beat_alignment import beat_report
from dancelm_tools.bits_groups import group_report, read_situations
from dancelm_tools.controlled_first import check_joints, controlled_first_report
from dancelm_tools.corpus import Corpus, DataError
from dancelm_tools.genre_claims import claims_lines, claims_report, real_clips_by_genre
from dancelm_tools.genre_steering import generate_per_value, steering_report
from dancelm_tools.kinetic_fid import fid_report
from dancelm_tools.linear_baseline import LinearBaseline
from dancelm_tools.model_file import read_model_file
from dancelm_tools.motion_stats import clip_stats
from dancelm_tools.output_paths import write_via_temporary
from dancelm_tools.plausibility import NoDataPieces, plausibility_report
from dancelm_tools.scoring import (
    bits_report,
    per_channel_bits,
    sequence_token_bits,
    with_conditions,
)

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


def _linear_facts(lb: LinearBaseline, tok, clips: list[dict]) -> dict:
    return {
        "fitted_on": f"{len(clips)} train clips, {lb.fit_frames} frames",
        "history_frames": lb.history,
        "scale_rule": "median |train residual| / ln 2 per channel",
        "ridge_per_channel": dict(zip(tok.channel_names, lb.ridge.tolist())),
        "ridge_holdout_bits_per_frame": {str(k): v for k, v in lb.ridge_grid_bits.items()},
    }


def linear_baselines(
    corpus: Corpus, train: list[dict], split_fb: list[np.ndarray], clips: list[dict]
) -> tuple[dict, dict]:
    """`linear` fitted on all train clips; `linear_same_genre`: each scored clip under the
    baseline fitted on the train clips of its own genre (all train where it has none),
    reported when some genre's train clips are fewer than all. Returns (the report, name ->
    per-clip channel bit totals in `clips` order)."""
    tok = corpus.tokenizer
    out = {}
    lb = LinearBaseline.fit(corpus, train)
    per_clip = {"linear": [lb.channel_bits([fb])[0] for fb in split_fb]}
    frames = int(sum(len(fb) for fb in split_fb))
    totals = np.sum(per_clip["linear"], axis=0)
    out["linear"] = {
        **bits_report(tok, with_separator(totals), frames),
        **_linear_facts(lb, tok, train),
    }
    genre = [c["conditions"].get("genre", "none") for c in clips]
    by_genre = {
        g: [t for t in train if t["conditions"].get("genre", "none") == g] for g in set(genre)
    }
    if not any(0 < len(v) < len(train) for v in by_genre.values()):
        return out, per_clip
    fits, models = {}, {}
    for g in sorted(set(genre)):
        own = by_genre[g]
        try:
            model = LinearBaseline.fit(corpus, own) if 0 < len(own) < len(train) else lb
        except ValueError:  # clips too short to fit on their own
            model, own = lb, train
        fits[g] = f"{len(own)} train clips" if model is not lb else "all train clips"
        models[g] = model
    per_clip["linear_same_genre"] = [
        models[g].channel_bits([fb])[0] for fb, g in zip(split_fb, genre)
    ]
    totals = np.sum(per_clip["linear_same_genre"], axis=0)
    out["linear_same_genre"] = {
        **bits_report(tok, with_separator(totals), frames),
        "fitted_on_per_genre": fits,
    }
    return out, per_clip


# ----------------------------------------------------------------------------- evaluation


def clip_beats(model, corpus: Corpus, clip: dict):
    """The clip's per-frame beats for a model with beat inputs (None otherwise: no beat)."""
    if not getattr(getattr(model, "config", None), "beat_inputs", False):
        return None
    return corpus.beats(clip)


def model_clip_totals(
    model, corpus: Corpus, clips: list[dict], conditioned: bool, device
) -> list[np.ndarray]:
    """Per clip, the total bits of each slot of its frames (channels..., separator) under
    either architecture, the native scorer's sliding windows (scoring.sequence_token_bits
    dispatches on the model: flat GPT or frame-level). Conditioned: the clip's own
    conditioning tokens and beats; otherwise every condition `none` and no beat."""
    tok = corpus.tokenizer
    none_prefix = np.asarray(tok.prefix({}), dtype=np.int64)
    out = []
    for clip in clips:
        seq = corpus.sequence(clip)
        beats = clip_beats(model, corpus, clip) if conditioned else None
        if not conditioned:
            seq = with_conditions(seq, none_prefix)
        bits = sequence_token_bits(
            model, seq, tok.prefix_length, tok.tokens_per_frame, device, beats=beats
        )
        out.append(per_channel_bits(bits, tok.tokens_per_frame))
    return out


def model_slot_totals(
    model, corpus: Corpus, clips: list[dict], conditioned: bool, device
) -> tuple[np.ndarray, int]:
    """(total bits of each slot of the frame: channels..., separator; frames) of the clips
    (model_clip_totals summed)."""
    per = model_clip_totals(model, corpus, clips, conditioned, device)
    return np.sum(per, axis=0), int(sum(c["frames"] for c in clips))


def model_bits(model, corpus: Corpus, clips: list[dict], conditioned: bool, device) -> dict:
    return bits_report(
        corpus.tokenizer, *model_slot_totals(model, corpus, clips, conditioned, device)
    )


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
            for j in joints
        },
        "per_joint_max_abs_error_deg": {
            j: float(max(x["per_joint_max_abs_error_deg"][j] for x in q)) for j in joints
        },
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


def steering_values(tok, corpus: Corpus, args) -> tuple[str, list[str]]:
    """(group, values) whose steering is tested: --steer-values, or every value of the
    group (but none) with a train clip long enough for one classifier window (a value
    without one could not be recognised: corpus_all's `run` clips are all shorter than 4 s);
    for genres of a corpus with AIST++ clips, only the AIST++ genres (the paper's ten)."""
    group = args.steer_group
    if group not in tok.conditions:
        raise DataError(
            f"--steer-group {group}: not a conditioning group of the model "
            f"({', '.join(tok.conditions)})"
        )
    known = [v for v in tok.conditions[group] if v != "none"]
    if args.steer_values:
        values = [v for v in args.steer_values.split(",") if v]
        bad = [v for v in values if v not in known]
        if bad:
            raise DataError(
                f"--steer-values: {', '.join(bad)} not among the model's {group} "
                f"values ({', '.join(known) or 'none'})"
            )
        return group, values
    window = max(4, int(round(args.window_seconds * tok.fps)))  # motion_stats.steering_features
    long_enough = [c for c in corpus.split("train") if c["frames"] >= window]
    in_train = {c["conditions"].get(group) for c in long_enough}
    aist = {c["conditions"].get(group) for c in long_enough if c.get("source") == "aistpp"}
    if group == "genre" and aist:
        in_train = aist
    return group, [v for v in known if v in in_train]


def guidance_values(option: str | None, default: float, architecture: str) -> list[float]:
    """--guidance's comma-separated scales, or 1 and the model's recommended one; a flat
    GPT knows only 1."""
    if option:
        try:
            values = [float(v) for v in option.split(",") if v.strip()]
        except ValueError:
            raise DataError(f"--guidance {option}: expected numbers separated by commas") from None
        if architecture != "frame" and any(v != 1.0 for v in values):
            raise DataError(f"--guidance {option}: a flat GPT model has no guidance (only 1)")
        bad = [v for v in values if not 0.0 <= v <= 10.0]
        if bad:
            raise DataError(f"--guidance: {bad[0]:g} is outside 0 to 10")
    else:
        values = [1.0, float(default)] if architecture == "frame" else [1.0]
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def guidance_key(g: float) -> str:
    return f"{g:g}"


def long_dance_stats(native, corpus: Corpus, split: str, args, log):
    """(the split's statistics and a long unconditioned dance's against them, that dance,
    the same dance with the contact step off: None for a model without contact channels)."""
    tok = corpus.tokenizer
    joints = kept_joint_indices(tok)
    fps = tok.fps
    data_clips = [tok.decode(corpus.sequence(c)) for c in corpus.split(split)]
    data = mean_stats(data_clips, joints)
    out = {"data": data}

    # One long unconditioned dance: does it freeze or blow up as it goes on? (Every
    # condition none, no beat: guidance has nothing to mix.)
    t0 = time.time()
    n_long = int(round(args.long_seconds * fps))
    long_clip = native.generate(
        n_long,
        {},
        seed=args.seed,
        temperature=args.temperature,
        top_p=args.top_p,
        threads=args.threads,
    )[0]
    long_s = time.time() - t0
    thirds = []
    for i in range(3):
        part = long_clip.slice(i * n_long // 3, (i + 1) * n_long // 3)
        s = clip_stats(part, joints)
        s["angular_speed_ratio"] = s["angular_speed_deg_s"] / data["angular_speed_deg_s"]
        thirds.append(s)
    out["long"] = {
        "seconds": args.long_seconds,
        "conditions": "none",
        "generation_s": round(long_s, 1),
        "frames_per_s": round(n_long / long_s, 1),
        "overall": clip_stats(long_clip, joints),
        "thirds": thirds,
        "speed_within_factor_2": bool(all(0.5 <= t["angular_speed_ratio"] <= 2.0 for t in thirds)),
    }
    out["long"]["overall"]["angular_speed_ratio"] = (
        out["long"]["overall"]["angular_speed_deg_s"] / data["angular_speed_deg_s"]
    )
    out["long_speed_trace"] = _speed_trace(long_clip, joints)
    log(f"generated {args.long_seconds:g} s unconditioned in {long_s:.0f} s")
    long_off = None
    if tok.contact_channels and not args.no_plausibility:  # the step's share of the figures
        long_off = native.generate(
            n_long,
            {},
            seed=args.seed,
            temperature=args.temperature,
            top_p=args.top_p,
            threads=args.threads,
            feet_on_floor=False,
        )[0]
    return out, long_clip, long_off


def steering_stats(
    native,
    corpus: Corpus,
    split: str,
    args,
    log,
    data: dict,
    guidance=None,
    claims_real: dict | None = None,
):
    """(statistics and genre steering of dances generated per steering value at this
    guidance (dancer and music none), the generated clips). claims_real: the real clips of
    the genre claims (genre_claims.real_clips_by_genre), decoded once for every guidance."""
    tok = corpus.tokenizer
    joints = kept_joint_indices(tok)
    out = {"guidance": guidance}
    group, values = steering_values(tok, corpus, args)
    if not args.steer_values:
        short = sorted(
            {c["conditions"].get(group, "none") for c in corpus.split("train")}
            - set(values)
            - {"none"}
        )
        if short:
            out["steer_values_left_out"] = {
                v: f"no AIST++ train clip of {args.window_seconds:g} s or more" for v in short
            }
            log(f"steering: {', '.join(short)} left out")
    n_gen = int(round(args.gen_seconds * tok.fps))
    generated = generate_per_value(
        native, group, values, n_gen, args.gen_variations, args, log, guidance=guidance
    )
    per_genre = {v: mean_stats(clips, joints) for v, clips in generated.items()}
    if not per_genre:  # no values to steer with: unconditioned dances stand for the model
        free = native.generate(
            n_gen, {}, seed=args.seed + 2, variations=args.gen_variations, threads=args.threads
        )
        generated = {"none": free}
        summary = mean_stats(free, joints)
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

    if group == "genre":  # the paper's claims about genres, generated against real
        chosen = {v: generated[v] for v in values if v in generated}
        real = claims_real if claims_real is not None else real_clips_by_genre(corpus, values)
        out["genre_claims"] = claims_report(real, chosen)

    # Genre steering: a classifier fitted on real train windows labels generated ones.
    if len(values) < 2:
        out["genre_separability"] = {
            "skipped": f"fewer than two {group} values with train clips ({values})"
        }
    else:
        try:
            out["genre_separability"] = steering_report(
                corpus, split, group, values, {v: generated[v] for v in values}, args.window_seconds
            )
        except ValueError as e:
            out["genre_separability"] = {"skipped": str(e)}
    return out, [c for clips in generated.values() for c in clips]


def fid_real_clips(corpus: Corpus, split: str) -> list:
    """The real clips FID_k compares with: the split's AIST++ clips (the steering dances are
    of AIST++ genres), all the split's clips when it has none."""
    clips = corpus.split(split)
    aist = [c for c in clips if c.get("source") == "aistpp"]
    tok = corpus.tokenizer
    return [tok.decode(corpus.sequence(c)) for c in (aist or clips)]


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
    from dancelm_tools.motion_stats import angular_speed

    s = angular_speed(clip, joints).mean(axis=1)
    w = max(1, int(round(seconds * clip.fps)))
    return [float(s[a : a + w].mean()) for a in range(0, len(s) - w + 1, w)]


def evaluate(model_path: str, corpus_dir: str, split: str, args, log=print) -> dict:
    corpus = Corpus(corpus_dir)
    tok = corpus.tokenizer
    model, meta = read_model_file(model_path)
    if meta["tokenizer_spec"] != json.loads(corpus.spec_json):
        raise DataError(
            f"{model_path}: its tokenizer spec differs from the corpus's "
            f"({corpus_dir}/tokenizer.json): the tokens would not mean the same"
        )
    clips = corpus.split(split)
    if not clips:
        raise DataError(f"{corpus_dir}: no clips in split '{split}'")
    train = corpus.split("train")
    if not train:
        raise DataError(f"{corpus_dir}: no train clips to fit the baselines on")
    torch.set_num_threads(args.threads or os.cpu_count() or 1)
    device = "cpu"
    first_joints = [j for j in args.first_joints.split(",") if j]
    check_joints(tok, first_joints)  # bad options fail before any work
    if not args.no_generate:
        steering_values(tok, corpus, args)
        guidance_values(
            args.guidance,
            meta["sampling_defaults"]["guidance"],
            meta["model_config"].get("architecture", "gpt"),
        )
        genres = tok.conditions["genre"]
        if args.demo_genre and args.demo_genre not in genres:
            raise DataError(
                f"--demo-genre {args.demo_genre}: not among the model's genres "
                f"({', '.join(genres)})"
            )

    arch = meta["model_config"].get("architecture", "gpt")
    t0 = time.time()
    timings, cpu = {}, {}  # wall-clock and CPU seconds (all threads) per part
    c0 = c1 = time.process_time()
    result = {
        "model": os.path.abspath(model_path),
        "corpus": os.path.abspath(corpus_dir),
        "split": split,
        "clips": len(clips),
        "frames": sum(c["frames"] for c in clips),
        "architecture": arch,
        "parameters": model.num_params(),
        "provenance": meta["provenance"],
    }
    model_per_clip = model_clip_totals(model, corpus, clips, True, device)
    slots, slot_frames = np.sum(model_per_clip, axis=0), result["frames"]
    result["model_conditioned"] = bits_report(tok, slots, slot_frames)
    result["model_unconditioned"] = model_bits(model, corpus, clips, False, device)
    result["scored_with_beats"] = bool(clip_beats(model, corpus, clips[0]) is not None)
    timings["model_scoring"] = round(time.time() - t0, 1)
    cpu["model_scoring"] = round(time.process_time() - c0, 1)
    log(f"model scored in {timings['model_scoring']:.0f} s")

    # Bits of the free channels given the controlled ones, canonical vs controlled-first.
    t1, c1 = time.time(), time.process_time()
    result["controlled_first"] = controlled_first_report(
        model,
        corpus,
        clips,
        first_joints,
        slots,
        slot_frames,
        beats_of=lambda c: clip_beats(model, corpus, c),
    )
    timings["controlled_first"] = round(time.time() - t1, 1)
    cpu["controlled_first"] = round(time.process_time() - c1, 1)
    t1, c1 = time.time(), time.process_time()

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
    linear, linear_per_clip = linear_baselines(corpus, train, split_fb, clips)
    result["baselines"] = {
        "uniform": bits_report(tok, with_separator(uniform * frames), frames),
        "marginal": bits_report(tok, with_separator(tot_m), frames),
        "previous_frame": {
            **bits_report(tok, with_separator(best[1]), frames),
            "beta": best[0],
            "beta_grid": grid,
        },
        **linear,
    }
    timings["baselines"] = round(time.time() - t1, 1)
    cpu["baselines"] = round(time.process_time() - c1, 1)
    log(f"baselines fitted and scored in {timings['baselines']:.0f} s")
    best_name = min(result["baselines"], key=lambda k: result["baselines"][k]["bits_per_frame"])
    best_bpf = result["baselines"][best_name]["bits_per_frame"]
    mb = result["model_conditioned"]["bits_per_frame"]
    result["best_baseline"] = {
        "name": best_name,
        "bits_per_frame": best_bpf,
        "model_margin_bits": best_bpf - mb,
        "model_relative": mb / best_bpf,
    }
    situations = read_situations(
        [args.aist_manifest]
        if args.aist_manifest
        else corpus.index["sources"].get("aist_manifests", [])
    )
    result["bits_by_group"] = {
        "parts": "all channels, joints (neither root nor contact), contact, root",
        "groups": group_report(
            tok,
            clips,
            situations,
            {"model": [t[: tok.channels] for t in model_per_clip], **linear_per_clip},
        ),
    }
    result["quantization"] = quantization_of(clips)

    if not args.no_generate:
        native = dancelm_native.Model.load(model_path)
        gvals = guidance_values(args.guidance, meta["sampling_defaults"]["guidance"], arch)
        default_g = meta["sampling_defaults"]["guidance"] if arch == "frame" else 1.0
        shown_g = default_g if default_g in gvals else gvals[-1]
        result["guidance"] = {"values": gvals, "default": default_g, "shown": shown_g}
        t1, c1 = time.time(), time.process_time()
        result["generation"], long_clip, long_off = long_dance_stats(
            native, corpus, split, args, log
        )
        timings["generation"] = round(time.time() - t1, 1)
        cpu["generation"] = round(time.process_time() - c1, 1)
        real_for_fid = fid_real_clips(corpus, split)
        beats_on = (
            not args.no_beats
            and bool(meta["model_config"].get("beat_inputs"))
            and bool(args.beat_tempi)
        )
        if not beats_on:
            result["beats"] = {
                "skipped": "--no-beats"
                if args.no_beats
                else "the model has no beat inputs"
                if not meta["model_config"].get("beat_inputs")
                else "no --beat-tempi"
            }
        group, values = steering_values(tok, corpus, args)
        claims_real = real_clips_by_genre(corpus, values) if group == "genre" else None
        by_g = {}
        for g in gvals:
            entry = {}
            t1, c1 = time.time(), time.process_time()
            entry["generation"], gen_clips = steering_stats(
                native,
                corpus,
                split,
                args,
                log,
                result["generation"]["data"],
                guidance=g,
                claims_real=claims_real,
            )
            entry["fid"] = fid_report(real_for_fid, gen_clips, args.fid_seconds)
            _add_time(timings, cpu, "steering", t1, c1)
            if not args.no_plausibility:
                t1, c1 = time.time(), time.process_time()
                try:
                    entry["plausibility"] = plausibility_report(
                        native,
                        corpus,
                        split,
                        args,
                        log,
                        long_clip=long_clip if g == shown_g else None,
                        long_clip_off=long_off if g == shown_g else None,
                        guidance=g,
                    )
                except NoDataPieces as e:  # no clip of the split longer than the prompt
                    entry["plausibility"] = {"skipped": str(e)}
                _add_time(timings, cpu, "plausibility", t1, c1)
            if beats_on:
                t1, c1 = time.time(), time.process_time()
                group, values = steering_values(tok, corpus, args)
                entry["beats"] = beat_report(
                    native, corpus, split, args, g, log, genres=values if group == "genre" else ()
                )
                _add_time(timings, cpu, "beats", t1, c1)
            by_g[guidance_key(g)] = entry
        result["by_guidance"] = by_g
        # The shown guidance's figures where a reader looks first.
        shown = by_g[guidance_key(shown_g)]
        result["generation"].update(shown["generation"])
        result["fid"] = shown["fid"]
        if "plausibility" in shown:
            result["plausibility"] = shown["plausibility"]
        if "beats" in shown:
            result["beats"] = shown["beats"]
    result["timings_s"] = timings
    result["cpu_s"] = cpu
    result["threads"] = args.threads
    result["evaluation_s"] = round(time.time() - t0, 1)
    result["evaluation_cpu_s"] = round(time.process_time() - c0, 1)
    return result


def _add_time(timings: dict, cpu: dict, part: str, t1: float, c1: float) -> None:
    timings[part] = round(timings.get(part, 0.0) + time.time() - t1, 1)
    cpu[part] = round(cpu.get(part, 0.0) + time.process_time() - c1, 1)


# ----------------------------------------------------------------------------- output


def _pct(v) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{100 * v:.0f}%"


def _num(v, fmt: str = ".2f") -> str:
    return "n/a" if v is None or not np.isfinite(v) else format(v, fmt)


def summary_lines(r: dict) -> list[str]:
    """The report as text (what evaluate.py prints): its sections in order, each section
    empty when the report lacks its part."""
    return [line for section in SUMMARY_SECTIONS for line in section(r)]


def _headline_lines(r: dict) -> list[str]:
    """The split, the model, bits/frame of the model and the baselines, the verdict."""
    lines = [
        f"{r['split']}: {r['clips']} clips, {r['frames']} frames; model "
        f"({r.get('architecture', 'gpt')}) {r['parameters']:,} parameters",
        f"{'':28s}{'bits/frame':>12s}",
    ]
    rows = [
        ("model (conditioned)", r["model_conditioned"]),
        ("model (unconditioned)", r["model_unconditioned"]),
    ]
    rows += [(f"baseline: {k}", v) for k, v in r["baselines"].items()]
    for name, rep in rows:
        lines.append(f"{name:28s}{rep['bits_per_frame']:12.1f}")
    b = r["best_baseline"]
    verdict = "better" if b["model_margin_bits"] > 0 else "WORSE"
    lines.append(
        f"model vs best baseline ({b['name']}): {verdict} by "
        f"{abs(b['model_margin_bits']):.1f} bits/frame "
        f"({100 * abs(1 - b['model_relative']):.1f}%)"
    )
    return lines


def _per_joint_lines(r: dict) -> list[str]:
    """Bits/frame per joint: the model, the previous-frame and the linear baselines."""
    lines = []
    pj_m = r["model_conditioned"]["per_joint_bits_per_frame"]
    pj_b = r["baselines"]["previous_frame"]["per_joint_bits_per_frame"]
    pj_l = r["baselines"]["linear"]["per_joint_bits_per_frame"]
    lines.append(f"{'joint':16s}{'model':>9s}{'prev-frame':>12s}{'linear':>9s}")
    for j in pj_m:
        lines.append(f"{j:16s}{pj_m[j]:9.2f}{pj_b[j]:12.2f}{pj_l[j]:9.2f}")
    return lines


def _controlled_first_lines(r: dict) -> list[str]:
    """The uncontrolled channels' bits in the canonical and the controlled-first order."""
    lines = []
    cf = r.get("controlled_first")
    if cf:
        can, first = cf["canonical"], cf["controlled_first"]
        lines.append(
            f"uncontrolled channels ({cf['uncontrolled_channels']}) given "
            f"{','.join(cf['joints'])}: {can['uncontrolled_bits_per_frame']:.2f} "
            f"bits/frame in the canonical order, "
            + (
                f"{first['uncontrolled_bits_per_frame']:.2f} with them first "
                f"(gain {cf['uncontrolled_gain_bits_per_frame']:.2f})"
                if first
                else f"controlled-first n/a ({cf['reason']})"
            )
        )
    return lines


def _group_lines(r: dict) -> list[str]:
    """Bits/frame by group (genre, ...): the model and the linear baselines."""
    lines = []
    bg = r.get("bits_by_group")
    if bg:
        names = [
            n
            for n in ("model", "linear", "linear_same_genre")
            if n in next(iter(bg["groups"].values()), {})
        ]
        lines.append(
            f"{'bits/frame by group':24s}{'frames':>7s}"
            + "".join(f"{n[:13] + ' all':>18s}{'joints':>8s}{'contact':>8s}" for n in names)
        )
        for g, row in bg["groups"].items():
            lines.append(
                f"  {g:22s}{row['frames']:7d}"
                + "".join(
                    f"{row[n]['all']:18.1f}{row[n]['joints']:8.1f}"
                    f"{_num(row[n].get('contact', float('nan')), '.2f'):>8s}"
                    for n in names
                )
            )
    return lines


def _quantization_lines(r: dict) -> list[str]:
    """The tokenizer's quantization error on the split."""
    lines = []
    q = r.get("quantization")
    if q:
        lines.append(
            f"quantization: mean {q['mean_abs_error_deg']:.3f} deg, max "
            f"{q['max_abs_error_deg']:.2f} deg (in range "
            f"{q['max_abs_in_range_error_deg']:.3f}), clamped "
            f"{100 * q['clamped_fraction']:.2f}%"
        )
    return lines


def _generation_lines(r: dict) -> list[str]:
    """Generated motion against the data: speed, freeze, skating, jitter, steering."""
    lines = []
    g = r.get("generation")
    if g:
        lines.append(
            f"generated vs data: angular speed ratio {g['ratios']['angular_speed']:.2f}, "
            f"freeze {g['ratios']['freeze_ratio_generated']:.2f} (data "
            f"{g['ratios']['freeze_ratio_data']:.2f}), foot skating ratio "
            f"{g['ratios']['foot_skating']:.2f}, jitter ratio {g['ratios']['jitter']:.2f}"
        )
        lg = g["long"]
        lines.append(
            f"{lg['seconds']:g} s dance: speed ratio by thirds "
            + ", ".join(f"{t['angular_speed_ratio']:.2f}" for t in lg["thirds"])
            + f"; freeze {lg['overall']['freeze_ratio']:.2f}; "
            f"{lg['frames_per_s']:.0f} frames/s"
        )
        gs = g.get("genre_separability")
        if gs and "skipped" in gs:
            lines.append(f"genre steering: skipped ({gs['skipped']})")
        elif gs:
            real = gs["accuracy_on_real_split"]
            cv = gs["cross_validation"]
            lines.append(
                f"genre steering: {_pct(gs['accuracy_on_generated'])} of "
                f"{gs['windows']} generated windows classed as their {gs['group']} "
                f"(chance {_pct(gs['chance'])}; per value "
                + ", ".join(
                    f"{v} {_pct(a)}" for v, a in gs["per_value_accuracy_on_generated"].items()
                )
                + ")"
            )
            lines.append(
                f"  classifier on real windows: {r['split']} {_pct(real)}, "
                f"train blocks {_pct(cv['blocked']['balanced_accuracy'])}, "
                f"train by take {_pct(cv['by_take']['balanced_accuracy'])} (balanced)"
            )
        if g.get("genre_claims"):
            lines.append("the paper's genre claims (generated against the train takes):")
            lines.extend(claims_lines(g["genre_claims"]))
    return lines


def _guidance_lines(r: dict) -> list[str]:
    """One line per guidance scale measured."""
    lines = []
    for key, e in (r.get("by_guidance") or {}).items():
        lines.append(guidance_line(key, e, r["split"]))
    return lines


def _beats_lines(r: dict) -> list[str]:
    """Beat alignment of generated dances, beside no beat, random phase and real takes."""
    lines = []
    b = r.get("beats")
    if b and "skipped" in b:
        lines.append(f"beats: skipped ({b['skipped']})")
    elif b:
        lines.append(
            f"beats at guidance {b['guidance']:g} ({len(b['runs'])} runs, sigma "
            f"{b['sigma_s']:g} s): BAS {_num(b['bas'], '.3f')}, no beat "
            f"{_num(b['no_beat_bas'], '.3f')}, random "
            f"phase {_num(b['random_phase_bas'], '.3f')}, real {r['split']} takes "
            f"{_num(b['real']['bas'], '.3f')} ({b['real']['takes']} takes; their random phase "
            f"{_num(b['real']['random_phase_bas'], '.3f')}); tempo followed in "
            f"{_pct(b['tempo_following']['fraction'])} of runs (no beat "
            f"{_pct(b['tempo_following']['no_beat_fraction'])})"
        )
    return lines


def _plausibility_lines(r: dict) -> list[str]:
    """Plausibility of generated motion beside the data's, per case and seed."""
    lines = []
    p = r.get("plausibility")
    if p and "skipped" in p:
        lines.append(f"plausibility: skipped ({p['skipped']})")
    elif p:
        d = p["data"]
        lines.append(
            f"plausibility ({p['frames']} frames after a {p['prompt_frames']}-frame "
            f"prompt)     floating  sinking  knee median  skating m/s  speed ratio  freeze"
        )
        lines.append(
            f"  {'data':32s}{_pct(d['floating_fraction']):>8s}"
            f"{_pct(d['sinking_fraction']):>9s}"
            f"{_num(d['knee_flexion_median_deg'], '.0f'):>12s}"
            f"{_num(d['foot_skating_m_s']):>13s}{'1.00':>13s}"
            f"{_num(d['freeze_ratio']):>8s}"
        )
        cases = []
        demo = p["cases"].get("demo_arms", {})
        if "per_seed" in demo:
            cases.append((f"demo arms ({demo['conditions'].get('genre')})", demo))
        cases += [
            (f"prompt {n}", c)
            for n, c in p["cases"]["real_prompt"]["prompts"].items()
            if "per_seed" in c
        ]
        for name, case in cases:
            for s in case["per_seed"]:
                lines.append(
                    f"  {name + ' v' + str(s['variation']):32s}"
                    f"{_pct(s['floating_fraction']):>8s}"
                    f"{_pct(s['sinking_fraction']):>9s}"
                    f"{_num(s['knee_flexion_median_deg'], '.0f'):>12s}"
                    f"{_num(s['foot_skating_m_s']):>13s}"
                    f"{_num(s['ratios']['angular_speed']):>13s}"
                    f"{_num(s['freeze_ratio']):>8s}"
                )
        for key, suffix in (("long", ""), ("long_contact_step_off", ", step off")):
            if key not in p:
                continue
            lo = p[key]
            label = f"{lo['seconds']:g} s unconditioned{suffix}"
            lines.append(
                f"  {label:32s}"
                f"{_pct(lo['overall']['floating_fraction']):>8s}"
                f"{_pct(lo['overall']['sinking_fraction']):>9s}"
                f"{_num(lo['overall']['knee_flexion_median_deg'], '.0f'):>12s}"
                f"{_num(lo['overall']['foot_skating_m_s']):>13s}"
                f"{_num(lo['ratios']['angular_speed']):>13s}"
                f"{_num(lo['overall']['freeze_ratio']):>8s}  (freeze by thirds "
                + ", ".join(_num(t["freeze_ratio"]) for t in lo["thirds"])
                + ")"
            )
    return lines


def _per_genre_lines(r: dict) -> list[str]:
    """Plausibility per genre, data beside generated."""
    lines = []
    p = r.get("plausibility")
    pg = p.get("per_genre") if p else None
    if pg:
        lines.append(
            f"plausibility per genre (real prompts, guidance {_num(p.get('guidance'), 'g')}; "
            "data / generated): skating m/s, PFC, penetration cm, floating"
        )
        for g, e in pg.items():
            d, gen = e["data"], e["generated"] or {}
            if "skipped" in d:
                continue
            lines.append(
                f"  {g:16s}"
                f"{_num(d['foot_skating_m_s'])} / {_num(gen.get('foot_skating_m_s'))}   "
                f"{_num(d['pfc'])} / {_num(gen.get('pfc'))}   "
                f"{_num(100 * d['penetration_m'], '.1f')} / "
                f"{_num(100 * gen['penetration_m'] if gen else None, '.1f')}   "
                f"{_pct(d['floating_fraction'])} / {_pct(gen.get('floating_fraction'))}"
            )
        lines.append(f"  contact step: {p.get('contact_step')}")
    return lines


def _timing_lines(r: dict) -> list[str]:
    """What the evaluation took, part by part."""
    lines = []
    t = r.get("timings_s")
    if t:
        c = r.get("cpu_s", {})
        parts = ", ".join(
            f"{k} {v:.0f} s (CPU {c.get(k, float('nan')):.0f} s)" for k, v in t.items()
        )
        lines.append(
            f"took {r['evaluation_s']:.0f} s, CPU {r.get('evaluation_cpu_s', 0):.0f} s: {parts}"
        )
    return lines


SUMMARY_SECTIONS = (
    _headline_lines,
    _per_joint_lines,
    _controlled_first_lines,
    _group_lines,
    _quantization_lines,
    _generation_lines,
    _guidance_lines,
    _beats_lines,
    _plausibility_lines,
    _per_genre_lines,
    _timing_lines,
)


def guidance_line(key: str, e: dict, split: str) -> str:
    """One line of the figures measured at one guidance scale."""
    parts = [f"guidance {key}:"]
    gs = e["generation"].get("genre_separability", {})
    if "accuracy_on_generated" in gs:
        per_value = [v for v in gs["per_value_accuracy_on_generated"].values() if v is not None]
        parts.append(
            f"steering {_pct(gs['accuracy_on_generated'])} over {len(gs['values'])} values "
            f"(min {_pct(min(per_value, default=None))}; "
            f"classifier on real {split} {_pct(gs['accuracy_on_real_split'])})"
        )
    f = e.get("fid", {})
    if "fid_k" in f:
        parts.append(
            f"FID_k {f['fid_k']:.1f}, diversity {f['diversity']:.2f} (real "
            f"{f['real_diversity']:.2f})"
        )
    parts.append(f"speed ratio {_num(e['generation']['ratios']['angular_speed'])}")
    p = e.get("plausibility", {})
    rp = [
        c
        for c in p.get("cases", {}).get("real_prompt", {}).get("prompts", {}).values()
        if "pooled" in c
    ]
    if rp:
        pooled = [c["pooled"] for c in rp]
        parts.append(
            f"real prompts: floating {_pct(np.mean([x['floating_fraction'] for x in pooled]))}, "
            f"sinking {_pct(np.mean([x['sinking_fraction'] for x in pooled]))}, PFC "
            f"{_num(np.nanmean([x['pfc'] for x in pooled]))}"
        )
    b = e.get("beats")
    if b:
        parts.append(f"BAS {_num(b['bas'], '.3f')}")
    return " ".join(parts[:1]) + " " + "; ".join(parts[1:])


def plot(r: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dancelm_tools.plausibility import plot_plausibility

    g = r.get("generation")
    p = r.get("plausibility")
    p = p if p and "cases" in p else None
    rows = 2 if p else 1
    fig, axes = plt.subplots(
        rows, 3 if g else 2, figsize=(17 if g else 11, 4.8 * rows), squeeze=False
    )
    top = axes[0]
    names = ["model\n(cond.)", "model\n(uncond.)"] + [k.replace("_", "\n") for k in r["baselines"]]
    vals = [r["model_conditioned"]["bits_per_frame"], r["model_unconditioned"]["bits_per_frame"]]
    vals += [v["bits_per_frame"] for v in r["baselines"].values()]
    ax = top[0]
    ax.bar(names, vals, color=["C0", "C0"] + ["C7"] * len(r["baselines"]))
    for i, v in enumerate(vals):
        ax.text(i, v, f"{v:.0f}", ha="center", va="bottom")
    ax.tick_params(axis="x", labelsize=7)
    ax.set_ylabel("bits / frame")
    ax.set_title(f"{r['split']} split ({r['frames']} frames)")
    ax = top[1]
    pj_m = r["model_conditioned"]["per_joint_bits_per_frame"]
    pj_b = r["baselines"]["previous_frame"]["per_joint_bits_per_frame"]
    pj_l = r["baselines"]["linear"]["per_joint_bits_per_frame"]
    xs = np.arange(len(pj_m))
    ax.bar(xs - 0.27, list(pj_m.values()), 0.27, label="model")
    ax.bar(xs, [pj_b[j] for j in pj_m], 0.27, label="previous frame", color="C7")
    ax.bar(xs + 0.27, [pj_l[j] for j in pj_m], 0.27, label="linear", color="C2")
    ax.set_xticks(xs, list(pj_m), rotation=60, ha="right")
    ax.set_ylabel("bits / frame")
    ax.set_title("per joint")
    ax.legend()
    if g:
        ax = top[2]
        trace = g["long_speed_trace"]
        ax.plot(np.arange(len(trace)), trace, label="generated (unconditioned)")
        d = g["data"]["angular_speed_deg_s"]
        ax.axhline(d, color="k", ls="--", label="data mean")
        ax.axhspan(d / 2, d * 2, color="green", alpha=0.08, label="x0.5 .. x2")
        ax.set_xlabel("seconds")
        ax.set_ylabel("mean joint angular speed (deg/s)")
        ax.set_title(f"{g['long']['seconds']:g} s generation")
        ax.legend()
    if p:
        plot_plausibility(axes[1], p)
    fig.tight_layout()
    with write_via_temporary(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def write_results(r: dict, prefix: str) -> None:
    """PREFIX.json (written under a temporary name, then renamed) and PREFIX.png."""
    with write_via_temporary(prefix + ".json") as tmp, open(tmp, "w", encoding="utf-8") as f:
        json.dump(r, f, indent=1)
    plot(r, prefix + ".png")
