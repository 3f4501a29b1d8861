"""Plausibility of generated motion (scripts/evaluate.py): does the body stand on the floor,
bend its knees as the data does, keep planted feet still, move at the data's speed, keep
moving? Every figure is computed the same way on the real data of the split.

Figures of a generated clip, all from the written motion by the one floor rule and the one
contact rule (native floor.h and foot_contact.h, docs/TRAINING.md "Floor and foot contact"),
never from the labels a sampler pinned; the floor is the prompt's (motion_stats.floor_height):
- floating_fraction: frames with both feet's low points more than FLOAT_HEIGHT (0.25 m)
  above the floor (motion_stats.floating_frames);
- sinking_fraction: frames whose lower foot's low point is more than SINK_DEPTH (0.1 m)
  under the floor (motion_stats.sunk_frames): the body has sunk through it;
- penetration_m: how far the lower foot's low point is under the floor, 0 above it, mean
  over frames (and penetration_p95_m, its 95th percentile);
- knee_flexion_deg: per frame and knee, the angle through which the knee swings the shank
  from its rest direction (0 = straight leg; motion_stats.knee_flexion): median,
  percentiles and a histogram;
- foot_skating_m_s: mean horizontal speed of the feet (the slower of ankle and toe) over the
  foot-frames the contact rule labels planted (motion_stats.contact_speeds), with the
  fraction of foot-frames in contact;
- pfc: EDGE's Physical Foot Contact score (motion_stats.pfc), frame-weighted over clips;
- angular_speed_deg_s: mean geodesic speed of the local rotations of the generated joints
  (the kept joints that are not controlled), and its ratio to the data's on the same joints;
- freeze_ratio: 1 s windows whose mean joint speed is under 0.05 m/s
  (motion_stats.freeze_ratio, generated joints).

Data: every clip of the split is cut into consecutive pieces of prompt_frames + frames
(a clip shorter than that is one shorter piece); the piece's first prompt_frames frames
give the floor and the figures are taken over the rest, exactly as for a continuation.

Cases (each `seeds` variations of one seeded, batched native generation, so any model
file works):
1. demo_arms: the demo's own case (scripts/blender/demo_scene.py + scripts/demo.sh): a body at
   rest, legs straight, standing as the add-on's SMPL rig stands, with only the arms
   keyed: both rise from the sides and wave (the gesture demo_scene.py keys every 10
   frames, interpolated between keys as Blender does to within 3 degrees). The first
   prompt_frames frames are the prompt; shoulders and elbows are controlled over the
   generated range; conditioned on the genre demo.sh picks (the first one that is not
   `none`) unless told otherwise.
2. real_prompt: real dance of the split as the prompt: prompt_frames frames ending at the
   middle of each of up to `real_prompts` clips (genres taken in turn), conditioned on
   the clip's own tokens, nothing controlled.
A 60 s generation is checked for freezing (and the rest) per third; without a prompt its
floor is the model's own (unprompted_floor: 0 for a tokenizer whose root height is measured
from the floor, else the floor rule over its first second).

Names to import: demo_arm_clip, ARM_JOINTS, motion_figures, summarise, data_figures,
unprompted_floor,
plausibility_report, plot_plausibility, NoDataPieces.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

import dancelm_native
from dancelm_tools.motion_stats import (
    FLOAT_HEIGHT,
    SINK_DEPTH,
    angular_speed,
    contact_speeds,
    floating_frames,
    floor_height,
    foot_low_points,
    freeze_ratio,
    knee_flexion,
    penetration_depths,
    pfc,
    sunk_frames,
)

ARM_JOINTS = ["left_shoulder", "right_shoulder", "left_elbow", "right_elbow"]
KNEE_HISTOGRAM_EDGES = list(range(0, 181, 10))
PERCENTILES = (5, 25, 50, 75, 95)
FIGURE_KEYS = (
    "floating_fraction",
    "sinking_fraction",
    "penetration_m",
    "knee_flexion_median_deg",
    "foot_skating_m_s",
    "contact_fraction",
    "pfc",
    "angular_speed_deg_s",
    "freeze_ratio",
)


class NoDataPieces(ValueError):
    """The split has no clip longer than the prompt: there is no data to compare with."""


# ----------------------------------------------------------------------------- the demo's case


def rig_standing_height() -> float:
    """Pelvis height of the add-on's SMPL rig at rest (addon/dancelm/smpl_rig.py stands its
    lowest joint 0.02 m above the ground)."""
    names, parents = dancelm_native.smpl_joint_names(), dancelm_native.smpl_parents()
    offsets = np.asarray(dancelm_native.smpl_offsets())
    world = np.zeros((len(names), 3))
    for j, p in enumerate(parents):
        world[j] = offsets[j] + (world[p] if p >= 0 else 0.0)
    return float(-world[:, 1].min() + 0.02)


KEY_STEP = 10  # scripts/blender/demo_scene.py keys the arms every 10 frames


def _gesture(t: float) -> dict:
    """The arm gesture of scripts/blender/demo_scene.py at time t: (angle, Blender axis) per
    joint."""
    rise = min(1.0, t / 1.5)
    lower = math.radians(70) * (1.0 - rise) - math.radians(25) * rise
    wave = math.radians(35) * math.sin(2 * math.pi * t / 1.3) * rise
    return {
        "left_shoulder": (lower, 1),
        "right_shoulder": (-lower, 1),
        "left_elbow": (-math.radians(30) - wave, 2),
        "right_elbow": (math.radians(30) + wave, 2),
    }


def _clamped_hermite(keys: np.ndarray, step: int, frames: int) -> np.ndarray:
    """(K, n) values keyed every `step` frames -> (frames, n): a cubic per span with the
    slope of the two neighbouring keys, flat at a key that is a local extreme and at the
    ends, the last key held: what Blender's default auto-clamped Bezier keys give (within
    3 degrees on this gesture, measured against Blender 5.0)."""
    slope = np.zeros_like(keys)
    before, after = keys[1:-1] - keys[:-2], keys[2:] - keys[1:-1]
    slope[1:-1] = np.where(before * after > 0, (keys[2:] - keys[:-2]) / (2 * step), 0.0)
    out = np.empty((frames, keys.shape[1]))
    for f in range(frames):
        i = f // step
        if i >= len(keys) - 1:
            out[f] = keys[-1]
            continue
        u = (f - i * step) / step
        out[f] = (
            (2 * u**3 - 3 * u**2 + 1) * keys[i]
            + (u**3 - 2 * u**2 + u) * step * slope[i]
            + (3 * u**2 - 2 * u**3) * keys[i + 1]
            + (u**3 - u**2) * step * slope[i + 1]
        )
    return out


def demo_arm_clip(frames: int, fps: float) -> "dancelm_native.Clip":
    """The demo scene's body: everything at rest but the arms, which rise from the sides
    and wave as scripts/blender/demo_scene.py keys them (every KEY_STEP frames, in between as
    Blender interpolates the keyed quaternions). demo_scene.py gives each rotation about an
    axis u of Blender's armature space (Z up, facing -Y); in SMPL space that is the same
    angle about A u, A = blender_to_smpl_axes()."""
    axes = np.asarray(dancelm_native.blender_to_smpl_axes())
    names = dancelm_native.smpl_joint_names()
    key_frames = np.arange(0, frames, KEY_STEP)  # Blender frames 1, 11, ...
    rot = np.zeros((frames, 24, 3))
    for joint in ARM_JOINTS:
        quats = []
        for f in key_frames:
            angle, axis = _gesture(f / fps)[joint]
            quats.append(np.r_[math.cos(angle / 2), math.sin(angle / 2) * axes[:, axis]])
        q = _clamped_hermite(np.array(quats), KEY_STEP, frames)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        q *= np.where(q[:, :1] < 0, -1.0, 1.0)
        half = np.arctan2(np.linalg.norm(q[:, 1:], axis=1), q[:, 0])
        sin_half = np.maximum(np.sin(half), 1e-12)[:, None]
        rot[:, names.index(joint)] = q[:, 1:] / sin_half * (2 * half)[:, None]
    trans = np.zeros((frames, 3))
    trans[:, 1] = rig_standing_height()
    return dancelm_native.Clip(fps, trans, rot)


# ----------------------------------------------------------------------------- figures


def motion_figures(clip, floor: float, joints: list[int], before=None) -> dict:
    """Raw per-frame material of one clip, to be pooled by `summarise`. `before` is the
    (24, 3) joint positions of the frame before the clip (the prompt's last), if any. Every
    foot figure comes from the written motion by the one floor and contact rules, never
    from what a sampler pinned."""
    pos = np.asarray(clip.joint_positions())
    low = foot_low_points(clip)
    return {
        "frames": clip.frames,
        "floating": floating_frames(low, floor),
        "sunk": sunk_frames(low, floor),
        "penetration": penetration_depths(low, floor),
        "knee": knee_flexion(clip).ravel(),
        "contact": contact_speeds(clip, floor, before=before, positions=pos),
        "foot_frames": 2 * clip.frames,
        "pfc": pfc(pos, clip.fps),
        "speed": (angular_speed(clip, joints) if clip.frames > 1 else np.zeros((0, len(joints)))),
        "freeze": freeze_ratio(pos, clip.fps, joints),
        "freeze_frames": clip.frames,
    }


def summarise(raws: list[dict]) -> dict:
    """Pools the raw material of several clips into the figures (module notes)."""
    floating = np.concatenate([r["floating"] for r in raws])
    sunk = np.concatenate([r["sunk"] for r in raws])
    depth = np.concatenate([r["penetration"] for r in raws])
    knee = np.concatenate([r["knee"] for r in raws])
    contact = np.concatenate([r["contact"] for r in raws])
    speed = np.concatenate([r["speed"] for r in raws])
    fr = [(r["freeze"], r["freeze_frames"]) for r in raws if np.isfinite(r["freeze"])]
    pf = [(r["pfc"], r["frames"]) for r in raws if np.isfinite(r["pfc"])]
    hist, _ = np.histogram(knee, bins=KNEE_HISTOGRAM_EDGES)
    return {
        "frames": int(sum(r["frames"] for r in raws)),
        "floating_fraction": float(floating.mean()) if len(floating) else float("nan"),
        "sinking_fraction": float(sunk.mean()) if len(sunk) else float("nan"),
        "penetration_m": float(depth.mean()) if len(depth) else float("nan"),
        "penetration_p95_m": float(np.percentile(depth, 95)) if len(depth) else float("nan"),
        "knee_flexion_median_deg": float(np.median(knee)) if len(knee) else float("nan"),
        "knee_flexion_percentiles_deg": {str(p): float(np.percentile(knee, p)) for p in PERCENTILES}
        if len(knee)
        else {},
        "knee_flexion_histogram": {
            "edges_deg": KNEE_HISTOGRAM_EDGES,
            "fraction": (hist / max(1, len(knee))).tolist(),
        },
        "foot_skating_m_s": float(contact.mean()) if len(contact) else float("nan"),
        "contact_fraction": float(len(contact) / max(1, sum(r["foot_frames"] for r in raws))),
        "pfc": (
            float(np.average([v for v, _ in pf], weights=[w for _, w in pf]))
            if pf
            else float("nan")
        ),
        "angular_speed_deg_s": float(speed.mean()) if speed.size else float("nan"),
        "per_joint_angular_speed_deg_s": speed.mean(axis=0).tolist() if speed.size else [],
        "freeze_ratio": (
            float(np.average([f for f, _ in fr], weights=[w for _, w in fr]))
            if fr
            else float("nan")
        ),
    }


def data_figures(clips: list, prompt_frames: int, frames: int, joints: list[int]) -> dict:
    """The figures of real clips, cut into (prompt, continuation) pieces (module notes)."""
    raws = []
    piece = prompt_frames + frames
    for clip in clips:
        for a in range(0, clip.frames - prompt_frames - 1, piece):
            b = min(clip.frames, a + piece)
            prompt = clip.slice(a, a + prompt_frames)
            cont = clip.slice(a + prompt_frames, b)
            raws.append(
                motion_figures(
                    cont, floor_height(prompt), joints, before=prompt.joint_positions()[-1]
                )
            )
    if not raws:
        raise NoDataPieces(
            f"no clip of the split is longer than the prompt ({prompt_frames} frames)"
        )
    return summarise(raws)


def _ratios(gen: dict, data: dict) -> dict:
    def ratio(key):
        d = data[key]
        return float(gen[key] / d) if d and np.isfinite(d) and np.isfinite(gen[key]) else None

    return {
        "angular_speed": ratio("angular_speed_deg_s"),
        "foot_skating": ratio("foot_skating_m_s"),
    }


# ----------------------------------------------------------------------------- cases


def _generated_joints(tok, controlled: list[str]) -> list[int]:
    names = dancelm_native.smpl_joint_names()
    return [names.index(j) for j in tok.joints if j not in controlled]


def _case(
    native,
    name: str,
    prompt,
    conditions: dict,
    control,
    controlled: list[str],
    frames: int,
    seeds: int,
    args,
    data_for,
    log,
    guidance=None,
    settings: dict | None = None,
) -> dict:
    tok = native.tokenizer
    joints = _generated_joints(tok, controlled)
    t0 = time.time()
    clips = native.generate(
        frames,
        conditions,
        prompt=prompt,
        control=control,
        control_joints=controlled,
        seed=args.seed,
        variations=seeds,
        temperature=args.temperature,
        top_p=args.top_p,
        threads=args.threads,
        guidance=guidance,
        **(settings or {}),
    )
    took = time.time() - t0
    prompt_pos = prompt.joint_positions()
    floor = floor_height(prompt)
    raws = [motion_figures(c, floor, joints, before=prompt_pos[-1]) for c in clips]
    data = data_for(joints)
    per_seed = []
    for v, raw in enumerate(raws):
        s = summarise([raw])
        per_seed.append(
            {
                "seed": args.seed,
                "variation": v,
                **{k: s[k] for k in FIGURE_KEYS},
                "ratios": _ratios(s, data),
            }
        )
    pooled = summarise(raws)
    log(
        f"plausibility {name}: {seeds} x {frames} frames in {took:.0f} s, floating "
        + ", ".join(f"{100 * p['floating_fraction']:.0f}%" for p in per_seed)
    )
    return {
        "conditions": conditions,
        "guidance": guidance,
        "settings": settings or {},
        "controlled": controlled,
        "prompt_frames": prompt.frames,
        "frames": frames,
        "floor_m": floor,
        "generation_s": round(took, 1),
        "per_seed": per_seed,
        "pooled": pooled,
        "ratios": _ratios(pooled, data),
        "max_floating_fraction": max(p["floating_fraction"] for p in per_seed),
    }


def unprompted_floor(tok, clip) -> float:
    """The floor of a dance generated without a prompt: the model's own, 0, when its
    tokenizer measures the root's height from the floor; for a model of absolute heights
    the one floor rule over the dance's first second (what stands in for a prompt)."""
    spec = json.loads(tok.spec_json())
    if spec.get("root_height") == "floor":
        return 0.0
    return floor_height(clip.slice(0, min(clip.frames, max(1, int(round(tok.fps))))))


def _real_prompt_clips(corpus, split: str, count: int) -> list[dict]:
    """Up to `count` clips of the split, taking the genres in turn."""
    by_genre: dict[str, list[dict]] = {}
    for c in corpus.split(split):
        by_genre.setdefault(c["conditions"].get("genre", "none"), []).append(c)
    picked, i = [], 0
    while len(picked) < count and any(i < len(v) for v in by_genre.values()):
        picked += [v[i] for v in by_genre.values() if i < len(v)][: count - len(picked)]
        i += 1
    return picked


def contact_step_available() -> bool:
    """Whether Model.generate has the contact step's switch (the `feet_on_floor` setting)."""
    return any(s["name"] == "feet_on_floor" for s in dancelm_native.SAMPLING_SETTINGS)


def per_genre_figures(data_clips: list, genres: list[str], real: dict, fig) -> dict:
    """genre -> the split's data of that genre and the pooled real-prompt cases of it
    (Break's floor work skews the ankle-based figures: compare within a genre)."""
    out = {}
    for g in sorted(set(genres)):
        cases = [c for c in real.values() if "pooled" in c and c["conditions"].get("genre") == g]
        clips = [d for d, gg in zip(data_clips, genres) if gg == g]
        try:
            data = {k: v for k, v in fig(clips).items() if k in FIGURE_KEYS or k == "frames"}
        except NoDataPieces as e:
            data = {"skipped": str(e)}
        gen = None
        if cases:
            pooled = [c["pooled"] for c in cases]
            w = np.array([p["frames"] for p in pooled], dtype=float)
            gen = {
                k: float(np.average([p[k] for p in pooled], weights=w))
                if all(np.isfinite(p[k]) for p in pooled)
                else float("nan")
                for k in FIGURE_KEYS
            }
            gen["frames"] = int(w.sum())
        out[g] = {"data": data, "generated": gen, "prompts": len(cases)}
    return out


def plausibility_report(
    native,
    corpus,
    split: str,
    args,
    log=print,
    long_clip=None,
    guidance=None,
    long_clip_off=None,
) -> dict:
    """Both cases (module notes) against the split's data; `long_clip` (a generation of
    about 60 s) is checked per third, and so is `long_clip_off` (the same with the contact
    step off) as "long_contact_step_off". args: plausibility_frames, plausibility_seeds,
    prompt_seconds, real_prompts (below 0: one per genre of the split), demo_genre, seed,
    temperature, top_p, threads; guidance None: the model's recommended scale."""
    tok = corpus.tokenizer
    fps = tok.fps
    frames = args.plausibility_frames
    prompt_frames = max(1, int(round(args.prompt_seconds * fps)))
    data_clips = [tok.decode(corpus.sequence(c)) for c in corpus.split(split)]
    cache: dict[tuple, dict] = {}

    def data_for(joints):
        key = tuple(joints)
        if key not in cache:
            cache[key] = data_figures(data_clips, prompt_frames, frames, joints)
        return cache[key]

    all_joints = _generated_joints(tok, [])
    out = {
        "float_height_m": FLOAT_HEIGHT,
        "sink_depth_m": SINK_DEPTH,
        "floor_rule": dict(dancelm_native.FLOOR_RULE),
        "contact_rule": dict(dancelm_native.CONTACT_RULE),
        "prompt_frames": prompt_frames,
        "frames": frames,
        "guidance": guidance,
        "data": data_for(all_joints),
        "cases": {},
    }

    # 1. The demo's case.
    missing = [j for j in ARM_JOINTS if j not in tok.joints]
    if missing:
        out["cases"]["demo_arms"] = {"skipped": f"the model does not tokenize {missing}"}
    else:
        genres = [g for g in tok.conditions.get("genre", []) if g != "none"]
        genre = args.demo_genre or (genres[0] if genres else "none")
        keyed = demo_arm_clip(prompt_frames + frames, fps)
        out["cases"]["demo_arms"] = _case(
            native,
            "demo_arms",
            keyed.slice(0, prompt_frames),
            {"genre": genre},
            keyed,
            ARM_JOINTS,
            frames,
            args.plausibility_seeds,
            args,
            data_for,
            log,
            guidance,
        )
        out["data_without_arms"] = data_for(_generated_joints(tok, ARM_JOINTS))

    # 2. Real dance of the split as the prompt.
    real = {}
    split_clips = corpus.split(split)
    genres = [c["conditions"].get("genre", "none") for c in split_clips]
    count = args.real_prompts if args.real_prompts >= 0 else len(set(genres))
    step = contact_step_available() and bool(tok.contact_channels)
    out["contact_step"] = (
        "real prompts generated with feet_on_floor on (contact_step_off: off)"
        if step
        else "not compared: Model.generate has no feet_on_floor setting in this build"
        if not contact_step_available()
        else "not compared: the model has no contact channels"
    )
    for c in _real_prompt_clips(corpus, split, count):
        clip = tok.decode(corpus.sequence(c))
        if clip.frames < prompt_frames:
            real[c["name"]] = {"skipped": f"{clip.frames} frames, shorter than the prompt"}
            continue
        end = max(prompt_frames, clip.frames // 2)

        prompt = clip.slice(end - prompt_frames, end)
        # The shipped sampling, and (for a contact model) the same prompt without the step.
        runs = {"": None, " (contact step off)": {"feet_on_floor": False}} if step else {"": None}
        cases = {
            suffix: _case(
                native,
                f"real_prompt {c['name']}{suffix}",
                prompt,
                dict(c["conditions"]),
                None,
                [],
                frames,
                args.plausibility_seeds,
                args,
                data_for,
                log,
                guidance,
                settings,
            )
            for suffix, settings in runs.items()
        }
        case = cases[""]
        if step:
            off = cases[" (contact step off)"]
            case["contact_step_off"] = {k: off[k] for k in ("per_seed", "pooled", "ratios")}
        case["prompt_clip"], case["prompt_start_frame"] = c["name"], end - prompt_frames
        real[c["name"]] = case
    done = [v for v in real.values() if "pooled" in v]
    out["cases"]["real_prompt"] = {
        "prompts": real,
        "max_floating_fraction": max((v["max_floating_fraction"] for v in done), default=None),
    }
    out["per_genre"] = per_genre_figures(
        data_clips,
        genres,
        real,
        lambda cl: data_figures(cl, prompt_frames, frames, all_joints),
    )

    for key, clip in (("long", long_clip), ("long_contact_step_off", long_clip_off)):
        if clip is not None:
            out[key] = _long_case(tok, clip, all_joints, out["data"])
    return out


def _long_case(tok, clip, joints: list[int], data: dict) -> dict:
    """The figures of a long unprompted dance, whole and by thirds, on its own floor."""
    floor = unprompted_floor(tok, clip)
    thirds = []
    for i in range(3):
        a, b = i * clip.frames // 3, (i + 1) * clip.frames // 3
        s = summarise([motion_figures(clip.slice(a, b), floor, joints)])
        thirds.append({k: s[k] for k in FIGURE_KEYS})
    whole = summarise([motion_figures(clip, floor, joints)])
    return {
        "seconds": clip.frames / tok.fps,
        "floor_m": floor,
        "overall": {k: whole[k] for k in FIGURE_KEYS},
        "thirds": thirds,
        "ratios": _ratios(whole, data),
    }


# ----------------------------------------------------------------------------- plot


def plot_plausibility(axes, p: dict) -> None:
    """Three panels: knee flexion histograms, floating fraction per case and seed, speed
    and skating ratios per case (data = 1)."""
    ax = axes[0]
    edges = np.array(KNEE_HISTOGRAM_EDGES)
    centres = (edges[:-1] + edges[1:]) / 2
    series = [("data", p["data"])]
    demo = p["cases"].get("demo_arms", {})
    if "pooled" in demo:
        series.append(("demo arms", demo["pooled"]))
    for name, case in p["cases"]["real_prompt"]["prompts"].items():
        if "pooled" in case:
            series.append((f"prompt {name}", case["pooled"]))
    for label, s in series:
        ax.plot(
            centres,
            s["knee_flexion_histogram"]["fraction"],
            marker=".",
            label=f"{label} (median {s['knee_flexion_median_deg']:.0f})",
            color="k" if label == "data" else None,
        )
    ax.set_xlabel("knee flexion (degrees)")
    ax.set_ylabel("fraction of knee-frames")
    ax.set_title("knee flexion")
    ax.legend(fontsize=7)

    ax = axes[1]
    labels, values = ["data"], [p["data"]["floating_fraction"]]
    cases = []
    if "per_seed" in demo:
        cases.append(("demo", demo))
    cases += [(n, c) for n, c in p["cases"]["real_prompt"]["prompts"].items() if "per_seed" in c]
    for name, case in cases:
        for s in case["per_seed"]:
            labels.append(f"{name}\nv{s['variation']}")
            values.append(s["floating_fraction"])
    if "long" in p:
        labels.append(f"{p['long']['seconds']:g} s")
        values.append(p["long"]["overall"]["floating_fraction"])
    xs = np.arange(len(values))
    ax.bar(xs, [100 * v for v in values], color=["k"] + ["C3"] * (len(values) - 1))
    ax.axhline(5, color="green", ls="--", lw=1, label="target 5%")
    ax.set_xticks(xs, labels, fontsize=6, rotation=60, ha="right")
    ax.set_ylabel(f"% frames, both ankles > {p['float_height_m']:g} m up")
    ax.set_title("floating")
    ax.legend(fontsize=7)

    ax = axes[2]
    names, speed, skate = [], [], []
    for name, case in cases:
        names.append(name)
        speed.append(case["ratios"]["angular_speed"] or 0.0)
        skate.append(case["ratios"]["foot_skating"] or 0.0)
    xs = np.arange(len(names))
    ax.bar(xs - 0.2, speed, 0.4, label="joint speed / data")
    ax.bar(xs + 0.2, skate, 0.4, label="foot skating / data", color="C1")
    ax.axhline(1, color="k", lw=1)
    ax.axhspan(0.5, 2.0, color="green", alpha=0.08)
    ax.set_xticks(xs, names, fontsize=7, rotation=30, ha="right")
    ax.set_title("against the data (1 = same)")
    ax.legend(fontsize=7)
