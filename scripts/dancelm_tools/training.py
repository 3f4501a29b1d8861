"""Training of a dance model on a prepared corpus, and its export (the logic behind
scripts/train.py, whose help and docs/TRAINING.md section 2 describe the phases, the samples,
the schedules and the run folder): train(args) runs it; validate, init_weights,
balanced_weights and config_settings are its parts that tests and benchmarks use.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
import platform
import time

import numpy as np
import torch
import torch.nn.functional as F

import dancelm_native
from dancelm_tools import condition_labels, data_credits
from dancelm_tools.corpus import Corpus, DataError
from dancelm_tools.distributed import World
from dancelm_tools.frame_model import (
    FRAME_CONFIGS,
    FrameConfig,
    FrameLM,
    fit_linear_paths,
    frame_config_for,
    linear_path_parameters,
)
from dancelm_tools.frame_training import FrameSampler
from dancelm_tools.model import GPT, GPTConfig, config_for
from dancelm_tools.model_file import conditioning_of, read_model_file, write_model_file
from dancelm_tools.output_paths import write_via_temporary
from dancelm_tools.scoring import per_channel_bits, sequence_token_bits, with_conditions

CHECKPOINT = "checkpoint.pt"


# ----------------------------------------------------------------------------- data


class Sampler:
    """Random training windows from a corpus split, with conditioning control."""

    def __init__(self, corpus: Corpus, clips: list[dict], block_size: int, seed: int):
        if not clips:
            raise DataError(f"{corpus.folder}: no clips to train on")
        self.corpus, self.clips = corpus, clips
        tok = corpus.tokenizer
        self.P, self.tpf = tok.prefix_length, tok.tokens_per_frame
        self.length = block_size + 1
        self.none_prefix = np.asarray(tok.prefix({}), dtype=np.int64)
        frames = np.array([c["frames"] for c in clips], dtype=np.float64)
        self.weights = frames / frames.sum()
        self.rng = np.random.default_rng(seed)

    def batch(self, size: int, conditioned: bool, cond_dropout: float):
        x = np.zeros((size, self.length), dtype=np.int64)
        y = np.full((size, self.length - 1), -1, dtype=np.int64)
        body_len = self.length - self.P
        window_frames = body_len // self.tpf
        for b in range(size):
            clip = self.clips[self.rng.choice(len(self.clips), p=self.weights)]
            seq = self.corpus.sequence(clip)
            start = int(self.rng.integers(0, max(1, clip["frames"] - window_frames + 1)))
            body = seq[self.P + start * self.tpf : self.P + start * self.tpf + body_len]
            prefix = seq[: self.P].copy()
            if not conditioned:
                prefix = self.none_prefix.copy()
            else:
                drop = self.rng.random(self.P - 1) < cond_dropout
                prefix[1:][drop] = self.none_prefix[1:][drop]
            n = self.P + len(body)
            x[b, : self.P], x[b, self.P : n] = prefix, body
            # Targets: every token after the prefix (the conditioning tokens are given).
            y[b, self.P - 1 : n - 1] = x[b, self.P : n]
        return torch.from_numpy(x[:, :-1]), torch.from_numpy(y)


def init_frame_layout(model: GPT, prefix: int, tpf: int, bins: int, seed: int) -> None:
    """Initialises the embeddings with the token layout (an initialisation only; the
    network and the file format are unchanged):
    - position embeddings after the prefix: sinusoids of the position whose periods divide
      the frame length (so every position knows its channel slot from step 0) and slower
      sinusoids (so a fixed offset such as "the same channel one frame back" is one linear
      map for attention to learn, as in the original Transformer's encoding);
    - bin embeddings: smooth cosine features of the bin index, so neighbouring bins start
      alike and copying a previous bin already predicts its neighbours (tied output).
    Measured on the CMU corpus (docs/MODEL_CARD.md): with the plain GPT-2 initialisation
    the demo model stayed above the previous-frame baseline within a CPU-sized run."""
    wte, wpe = model.transformer.wte.weight, model.transformer.wpe.weight
    n, C = wpe.shape
    half = C // 2
    pos = torch.arange(prefix, n).double() - prefix
    slot_h = torch.arange(1, half // 2 + 1).double()  # harmonics of the frame
    slot_h = ((slot_h - 1) % max(1, tpf // 2)) + 1
    slot_ang = 2 * math.pi * pos[:, None] * slot_h[None, :] / tpf
    slow = (
        torch.exp(
            -torch.arange(half - half // 2).double() / max(1, half - half // 2) * math.log(n / tpf)
        )
        * 2
        * math.pi
        / (2 * tpf)
    )
    slow_ang = pos[:, None] * slow[None, :]
    feats = torch.cat([slot_ang.cos(), slot_ang.sin(), slow_ang.cos(), slow_ang.sin()], dim=1)
    feats = feats[:, :C]
    b = torch.arange(bins).double() + 0.5
    k = torch.arange(1, C + 1).double()
    k = ((k - 1) % max(1, bins // 4)) + 1
    bin_feats = torch.cos(math.pi * b[:, None] * k[None, :] / bins)
    g = torch.Generator().manual_seed(seed + 4242)
    with torch.no_grad():
        wpe[prefix:] = (
            0.04 * feats + 0.01 * torch.randn(n - prefix, C, generator=g, dtype=torch.float64)
        ).to(wpe)
        wte[:bins] = (
            0.04 * bin_feats + 0.01 * torch.randn(bins, C, generator=g, dtype=torch.float64)
        ).to(wte)


# ----------------------------------------------------------------------------- schedule


def lr_at(progress: float, args) -> tuple[float, str]:
    """Learning rate and phase at overall progress 0..1 (two phases, each warmup+cosine)."""
    split = args.pretrain_fraction
    if progress < split:
        phase, p, peak = "pretrain", progress / split, args.lr
    else:
        phase = "finetune"
        p = (progress - split) / max(1e-9, 1.0 - split)
        peak = args.lr * (args.finetune_lr_scale if split > 0 else 1.0)
    warm = args.warmup_fraction
    if p < warm:
        return peak * (p / warm), phase
    q = min(1.0, (p - warm) / max(1e-9, 1.0 - warm))
    low = peak * args.min_lr_fraction
    return low + 0.5 * (peak - low) * (1.0 + math.cos(math.pi * q)), phase


# ----------------------------------------------------------------------------- evaluation


def validate(
    model,
    corpus: Corpus,
    clips: list[dict],
    conditioned: bool,
    device,
    max_frames: int | None,
    sliding: bool = False,
) -> float:
    """bits/frame over the clips (all conditions `none` unless conditioned)."""
    tok = corpus.tokenizer
    none_prefix = np.asarray(tok.prefix({}), dtype=np.int64)
    was_training = model.training
    model.eval()
    total_bits, total_frames = 0.0, 0
    budget = max_frames
    for clip in clips:
        seq = corpus.sequence(clip)
        if not conditioned:
            seq = with_conditions(seq, none_prefix)
        bits = sequence_token_bits(
            model,
            seq,
            tok.prefix_length,
            tok.tokens_per_frame,
            device,
            sliding=sliding,
            max_frames=None if sliding else budget,
            beats=corpus.beats(clip) if conditioned else None,
        )
        frames = len(bits) // tok.tokens_per_frame
        total_bits += float(per_channel_bits(bits, tok.tokens_per_frame).sum())
        total_frames += frames
        if budget is not None:
            budget -= frames
            if budget <= 0:
                break
    model.train(was_training)
    return total_bits / max(1, total_frames)


# ----------------------------------------------------------------------------- plotting


def plot(history: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    tr = [h for h in history if "train_bpf" in h]
    va = [h for h in history if "val_bpf" in h]
    if tr:
        ax.plot([h["step"] for h in tr], [h["train_bpf"] for h in tr], label="train", alpha=0.7)
    if va:
        ax.plot([h["step"] for h in va], [h["val_bpf"] for h in va], "o-", label="validation")
    ft = next((h["step"] for h in history if h.get("phase") == "finetune"), None)
    if ft is not None:
        ax.axvline(ft, color="grey", ls="--", lw=1, label="finetune starts")
    ax.set_xlabel("step")
    ax.set_ylabel("bits / frame")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with write_via_temporary(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- training


def setup_threads(args) -> None:
    if args.device == "cpu":
        # torch.get_num_threads() may start at 1 (seen with this PyTorch build): use every
        # core unless told.
        torch.set_num_threads(args.threads or os.cpu_count() or 1)


def make_optimizer(model, args) -> torch.optim.Optimizer:
    """AdamW, weight decay on matrices only. The frame model's linear location path gets
    its own group: no decay, and --linear-lr-scale times the learning rate (lr_scale)."""
    linear = {id(p) for p in linear_path_parameters(model)} if isinstance(model, FrameLM) else set()
    params = [(n, p) for n, p in model.named_parameters() if id(p) not in linear]
    decay = [p for n, p in params if p.dim() >= 2]
    no_decay = [p for n, p in params if p.dim() < 2]
    groups = [
        {"params": decay, "weight_decay": args.weight_decay, "lr_scale": 1.0},
        {"params": no_decay, "weight_decay": 0.0, "lr_scale": 1.0},
    ]
    if linear:
        groups.append(
            {
                "params": linear_path_parameters(model),
                "weight_decay": 0.0,
                "lr_scale": args.linear_lr_scale,
            }
        )
    return torch.optim.AdamW(groups, lr=args.lr, betas=(0.9, 0.95), eps=1e-8)


def init_weights(model, path: str) -> None:
    """--init-from: the weights of a run's checkpoint.pt or of a model file of the same
    configuration (a finetuning run that starts from a trained model)."""
    if path.endswith(".safetensors"):
        trained, _ = read_model_file(path)
        weights = trained.state_dict()
    else:
        weights = torch.load(path, map_location="cpu", weights_only=False)["model"]
    try:
        model.load_state_dict({k: v.float() for k, v in weights.items()})
    except RuntimeError as e:
        raise ValueError(f"--init-from {path}: not a model of this configuration ({e})") from None


def balanced_weights(clips: list[dict], group: str) -> np.ndarray:
    """Sampling weights that give every value of a conditioning group (e.g. genre) the same
    share of the windows, each clip within its value in proportion to its frames."""
    value = [c["conditions"].get(group, "none") for c in clips]
    frames = np.array([c["frames"] for c in clips], dtype=np.float64)
    total = {v: frames[[i for i, x in enumerate(value) if x == v]].sum() for v in set(value)}
    w = np.array([f / total[v] for f, v in zip(frames, value)])
    return w / w.sum()


def finetune_weights(
    finetuned: list[dict], kept: list[dict], keep: float, balance: str | None
) -> np.ndarray:
    """Sampling weights of the finetune's clips (`finetuned` then `kept`): the kept clips (the
    other train clips, e.g. CMU in an AIST++ finetune, so their styles are not forgotten) get
    the share `keep` of the windows in proportion to their frames, the finetuned clips the
    rest, in proportion to their frames or balanced over the values of a group."""
    if balance:
        fine = balanced_weights(finetuned, balance)
    else:
        frames = np.array([c["frames"] for c in finetuned], dtype=np.float64)
        fine = frames / frames.sum()
    if not kept:
        return fine
    frames = np.array([c["frames"] for c in kept], dtype=np.float64)
    return np.concatenate([(1.0 - keep) * fine, keep * frames / frames.sum()])


def build_model(args, corpus: Corpus, train_clips: list[dict], log) -> tuple:
    """(model, its config, window in frames) for --config: a flat GPT (CONFIGS) or a
    frame-level model (FRAME_CONFIGS), initialised as the options say."""
    tok = corpus.tokenizer
    torch.manual_seed(args.seed)
    if args.config in FRAME_CONFIGS:
        overrides = {"dropout": args.dropout}
        for key in ("block_frames", "mixtures", "linear_frames"):
            if getattr(args, key) is not None:
                overrides[key] = getattr(args, key)
        if args.softmax is not None:
            overrides["softmax"] = args.softmax == "on"
        overrides.update(config_settings(args.set, FrameConfig))
        cfg = frame_config_for(
            args.config, tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
        )
        model = FrameLM(cfg, contact_channels=2 if tok.contact_channels else 0)
        if cfg.linear_frames and not args.no_linear_init and not args.init_from:
            fit = fit_linear_paths(model, [corpus.frame_bins(c) for c in train_clips])
            log.line(
                f"linear location path fitted by ridge on {fit['frames']:,} train frames "
                f"(median logistic scale {fit['median_scale_bins']:.2f} bins)"
            )
        return model, cfg, cfg.block_frames
    overrides = {"dropout": args.dropout}
    if args.block_size:
        overrides["block_size"] = args.block_size
    overrides.update(config_settings(args.set, GPTConfig))
    cfg = config_for(args.config, tok.vocab_size, **overrides)
    model = GPT(cfg)
    if not args.plain_init:
        init_frame_layout(model, tok.prefix_length, tok.tokens_per_frame, tok.bins, args.seed)
    # The whole frames the native sampler's window holds before the predicted one.
    window = dancelm_native.ContextWindow(cfg.block_size, tok.prefix_length, tok.tokens_per_frame)
    return model, cfg, window.max_whole_frames


def config_settings(settings: list[str], config_class) -> dict:
    """--set KEY=VALUE overrides of config fields (ints, or true/false), checked by name."""
    known = {f.name: f.type for f in dataclasses.fields(config_class)}
    out = {}
    for item in settings or []:
        key, sep, value = item.partition("=")
        if not sep or key not in known or key in ("vocab_size", "architecture"):
            raise ValueError(
                f"--set {item!r}: expected KEY=VALUE with KEY one of "
                f"{sorted(k for k in known if k not in ('vocab_size', 'architecture'))}"
            )
        if value.lower() in ("true", "false"):
            out[key] = value.lower() == "true"
        else:
            try:
                out[key] = int(value)
            except ValueError:
                out[key] = float(value)
    return out


def batch_loss(model_fwd, sampler, args, conditioned: bool, device, tpf: int, world=None):
    """(loss to minimise, its bits/frame) of one training batch, either architecture.

    The sampler draws the global batch (--batch windows) and this process scores its rows
    (world.shard). The loss is the summed nats over the frame (or token) count of the whole
    global batch, times the process count since DistributedDataParallel averages the
    processes' gradients: so N processes compute the one-process gradient, and the
    bits/frame returned is the global batch's on every process."""
    world = world or World()
    drawn = sampler.batch(args.batch, conditioned, args.cond_dropout)
    batch = [t.to(device) for t in world.shard(drawn)]
    if isinstance(sampler, FrameSampler):
        prefix, bins, valid, order, beats = batch
        log_p = model_fwd(prefix, bins, order, beats=beats)  # (B, F, C) nats
        w = valid.to(log_p.dtype)
        nats, count = -(log_p.sum(-1) * w).sum(), w.sum()
        scale = 1.0 / math.log(2.0)  # nats per frame -> bits per frame
    else:
        x, y = batch
        logits = model_fwd(x)
        nats = F.cross_entropy(
            logits.reshape(-1, logits.size(-1)), y.reshape(-1), ignore_index=-1, reduction="sum"
        )
        count = (y != -1).sum()
        scale = tpf / math.log(2.0)  # nats per token -> bits per frame
    total_nats, total_count = world.sum(torch.stack([nats.detach().double(), count.double()]))
    total_count = max(1.0, float(total_count))
    loss = nats * (world.size / total_count)
    return loss, float(total_nats) / total_count * scale


def save_checkpoint(path: str, state: dict) -> None:
    with write_via_temporary(path) as tmp:
        torch.save(state, tmp)


class Log:
    def __init__(self, run_dir: str, active: bool):
        self.active = active
        self.text = (
            open(os.path.join(run_dir, "train.log"), "a", encoding="utf-8") if active else None
        )
        self.metrics = (
            open(os.path.join(run_dir, "metrics.jsonl"), "a", encoding="utf-8") if active else None
        )

    def line(self, s: str) -> None:
        if self.active:
            stamp = datetime.datetime.now().strftime("%H:%M:%S")
            self.text.write(f"{stamp} {s}\n")
            self.text.flush()

    def metric(self, d: dict) -> None:
        if self.active:
            self.metrics.write(json.dumps(d) + "\n")
            self.metrics.flush()


def train(args) -> dict:
    from tqdm import tqdm

    device = torch.device(args.device)
    if args.device == "cuda":
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        device = torch.device("cuda", local)
    world = World.start(device)  # one process, or this one of torchrun's (distributed.py)
    world.rows(args.batch)  # a global batch too small for the processes fails now
    setup_threads(args)
    main_rank = world.main
    os.makedirs(args.out, exist_ok=True)
    log = Log(args.out, main_rank)

    corpus = Corpus(args.corpus)
    tok = corpus.tokenizer
    train_clips = corpus.split("train")
    val_clips = corpus.split("val")

    def finetuned(c):
        return args.finetune_source in (None, c["source"]) and args.finetune_category in (
            None,
            c.get("category"),
        )

    finetune_clips = [c for c in train_clips if finetuned(c)]
    kept_clips = [c for c in train_clips if not finetuned(c)] if args.finetune_keep > 0 else []
    if not finetune_clips:
        raise DataError(
            f"{args.corpus}: no train clips from source '{args.finetune_source}'"
            f" and category '{args.finetune_category}'"
        )

    export_labels(args, corpus)  # a bad labels file fails now, not after the training

    ckpt_path = os.path.join(args.out, CHECKPOINT)
    state = None
    if main_rank and args.resume and os.path.exists(ckpt_path):
        state = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    state = world.object_from_main(state)  # rank 0's file, so the folder need not be shared
    if state is not None:
        saved = state["args"]
        for key in ("config", "steps", "max_minutes", "batch", "lr", "seed", "pretrain_fraction"):
            if getattr(args, key) != saved.get(key):
                log.line(f"resume: --{key} {getattr(args, key)} replaces {saved.get(key)}")

    model, cfg, window_frames = build_model(
        args, corpus, train_clips, log if state is None else Log(args.out, False)
    )
    if args.init_from and state is None:
        init_weights(model, args.init_from)
        log.line(f"weights from {args.init_from}")
    model = model.to(device)
    optimizer = make_optimizer(model, args)
    if isinstance(model, FrameLM):

        def make_sampler(clips, seed):
            return FrameSampler(
                corpus,
                clips,
                cfg.block_frames,
                seed,
                args.canonical_fraction,
                all_dropout=args.all_dropout,
                beat_dropout=args.beat_dropout,
            )
    else:

        def make_sampler(clips, seed):
            return Sampler(corpus, clips, cfg.block_size, seed)

    # One seed for every process: each draws the whole global batch and keeps its rows.
    pre_sampler = make_sampler(train_clips, args.seed * 1000)
    fine_sampler = make_sampler(finetune_clips + kept_clips, args.seed * 1000 + 500)
    fine_sampler.weights = finetune_weights(
        finetune_clips, kept_clips, args.finetune_keep, args.finetune_balance
    )
    step, elapsed, history = 0, 0.0, []
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        pre_sampler.rng.bit_generator.state = state["rng"]["pretrain"]
        fine_sampler.rng.bit_generator.state = state["rng"]["finetune"]
        torch.set_rng_state(state["rng"]["torch"])
        step, elapsed, history = state["step"], state["elapsed"], state["history"]
        log.line(f"resumed from {ckpt_path} at step {step} ({elapsed / 60:.1f} min trained)")
    if not world.main:
        # Dropout masks of their own on the other processes (rank 0 keeps the one-process
        # stream): with dropout > 0 a run matches one process in distribution only.
        seed = np.random.SeedSequence([args.seed, world.rank, step]).generate_state(1)[0]
        torch.manual_seed(int(seed))

    fwd = model
    if args.compile:
        fwd = torch.compile(model)
    if world.distributed:
        from torch.nn.parallel import DistributedDataParallel as DDP

        fwd = DDP(fwd, device_ids=[device.index] if device.type == "cuda" else None)
    autocast = (
        torch.autocast(device.type, dtype=torch.bfloat16)
        if args.bf16
        else torch.autocast(device.type, enabled=False)
    )

    if main_rank:
        log.line(
            f"config {args.config}: {model.num_params():,} parameters, window "
            f"{window_frames} frames, vocab {cfg.vocab_size}; {len(train_clips)} train clips "
            f"({sum(c['frames'] for c in train_clips):,} frames), {len(val_clips)} val "
            f"clips; device {device}, threads {torch.get_num_threads()}, compile "
            f"{args.compile}, bf16 {args.bf16}; {world.size} process(es), global batch "
            f"{args.batch} windows"
        )
    budget_s = args.max_minutes * 60.0 if args.max_minutes else None
    if not args.steps and budget_s is None:
        raise ValueError("give --steps or --max-minutes")

    def progress_of(step_, elapsed_):
        if args.steps:
            return step_ / args.steps
        return elapsed_ / budget_s

    # Frames (and tokens, separators included) one step trains on, for the throughput log.
    frames_per_step = args.batch * window_frames  # --batch is the global batch
    tokens_per_step = frames_per_step * tok.tokens_per_frame
    bar = tqdm(
        total=args.steps or int(budget_s),
        initial=step if args.steps else int(elapsed),
        unit="step" if args.steps else "s",
        disable=not main_rank or args.no_progress,
        desc="training",
    )
    model.train()
    t_last = time.time()
    window_bits, window_n = 0.0, 0
    stop_reason = "done"
    while True:
        progress = progress_of(step, elapsed)
        if progress >= 1.0:
            break
        if budget_s is not None and elapsed >= budget_s:
            stop_reason = "max-minutes"
            break
        lr, phase = lr_at(progress, args)
        for g in optimizer.param_groups:
            g["lr"] = lr * g.get("lr_scale", 1.0)
        sampler = pre_sampler if phase == "pretrain" else fine_sampler
        with autocast:
            loss, bpf = batch_loss(
                fwd,
                sampler,
                args,
                phase == "finetune" or args.pretrain_conditions,
                device,
                tok.tokens_per_frame,
                world,
            )
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), args.grad_clip)
        optimizer.step()
        step += 1
        now = time.time()
        elapsed += now - t_last
        t_last = now
        elapsed = world.from_main(elapsed)  # rank 0's clock: the same schedule and stop
        window_bits += bpf
        window_n += 1
        if args.steps:
            bar.update(1)
        else:
            bar.n = min(int(elapsed), int(budget_s))
            bar.refresh()
        bar.set_postfix(phase=phase, bpf=f"{bpf:.1f}", lr=f"{lr:.1e}")

        stopping = bool(args.stop_after) and step >= args.stop_after
        last = (
            progress_of(step, elapsed) >= 1.0
            or stopping
            or (budget_s is not None and elapsed >= budget_s)
        )
        if main_rank and (step % args.log_every == 0 or last):
            rec = {
                "step": step,
                "phase": phase,
                "lr": lr,
                "train_bpf": window_bits / window_n,
                "grad_norm": float(grad_norm),
                "elapsed_s": elapsed,
                "tokens_per_s": tokens_per_step * step / max(elapsed, 1e-9),
                "frames_per_s": frames_per_step * step / max(elapsed, 1e-9),
            }
            history.append(rec)
            log.metric(rec)
            log.line(
                f"step {step} {phase} lr {lr:.2e} train {rec['train_bpf']:.2f} bits/frame "
                f"grad {rec['grad_norm']:.2f} ({rec['tokens_per_s']:.0f} tokens/s, "
                f"{rec['frames_per_s']:.0f} frames/s)"
            )
            window_bits, window_n = 0.0, 0
        if main_rank and val_clips and (step % args.val_every == 0 or last):
            t0 = time.time()
            vb = validate(model, corpus, val_clips, phase == "finetune", device, args.val_frames)
            rec = {"step": step, "phase": phase, "val_bpf": vb, "elapsed_s": elapsed}
            history.append(rec)
            log.metric(rec)
            log.line(
                f"step {step} validation {vb:.2f} bits/frame ({phase} conditioning, "
                f"{time.time() - t0:.1f} s)"
            )
            t_last = time.time()  # validation time is not training time
        if main_rank and (step % args.ckpt_every == 0 or last):
            save_checkpoint(
                ckpt_path,
                {
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "step": step,
                    "elapsed": elapsed,
                    "history": history,
                    "args": vars(args),
                    "rng": {
                        "pretrain": pre_sampler.rng.bit_generator.state,
                        "finetune": fine_sampler.rng.bit_generator.state,
                        "torch": torch.get_rng_state(),
                    },
                    "tokenizer": corpus.spec_json,
                },
            )
            plot(history, os.path.join(args.out, "train.png"))
            t_last = time.time()
        if stopping:
            stop_reason = "stop-after"
            break
    bar.close()

    world.close()  # before the export, which only rank 0 does, however long it takes
    result = {
        "steps": step,
        "elapsed_s": elapsed,
        "stop": stop_reason,
        "parameters": model.num_params(),
        "history": history,
    }
    if main_rank:
        log.line(f"stopped at step {step} ({stop_reason}), {elapsed / 60:.1f} min")
        if args.export:
            result.update(export(model, corpus, args, step, elapsed, log, device))
    return result


def export_labels(args, corpus: Corpus) -> dict | None:
    """--conditioning-labels, checked against the corpus's conditioning values."""
    if not args.conditioning_labels:
        return None
    return condition_labels.load(
        args.conditioning_labels, conditioning_of(json.loads(corpus.spec_json))
    )


def export(model, corpus: Corpus, args, step: int, elapsed: float, log: Log, device) -> dict:
    """Writes the model file with provenance; returns the final validation figures."""
    model.eval()
    val_clips = corpus.split("val")
    figures = {}
    if val_clips and not args.no_final_eval:
        t0 = time.time()
        figures["val_bits_per_frame"] = validate(
            model, corpus, val_clips, True, device, None, sliding=True
        )
        if args.final_unconditioned:
            figures["val_bits_per_frame_unconditioned"] = validate(
                model, corpus, val_clips, False, device, None, sliding=True
            )
        log.line(
            f"final validation (sliding windows, as `dancelm score`): "
            f"{figures['val_bits_per_frame']:.2f} bits/frame conditioned"
            + (
                f", {figures['val_bits_per_frame_unconditioned']:.2f} unconditioned"
                if args.final_unconditioned
                else ""
            )
            + f" ({time.time() - t0:.0f} s)"
        )
    index = corpus.index
    sources = {c["source"] for c in index.get("clips", [])}
    provenance = {
        "data_credits": data_credits.credits_for(sources),
        "kind": "trained",
        "writer": "scripts/train.py",
        "config": args.config,
        "parameters": model.num_params(),
        "steps": step,
        "batch": args.batch,
        "wall_time_s": round(elapsed, 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip()
        + f", {torch.get_num_threads()} threads, device {args.device}",
        "torch": torch.__version__,
        "seed": args.seed,
        "data": {
            "corpus": os.path.abspath(corpus.folder),
            "sources": index["sources"],
            "frames": index["frames"],
            "fps": index["fps"],
            "val_clips": [c["name"] for c in val_clips],
        },
        "training": {
            "pretrain_fraction": args.pretrain_fraction,
            "cond_dropout": args.cond_dropout,
            "all_dropout": args.all_dropout,
            "beat_dropout": args.beat_dropout,
            "lr": args.lr,
            "finetune_lr_scale": args.finetune_lr_scale,
            "weight_decay": args.weight_decay,
            "dropout": args.dropout,
            "finetune_source": args.finetune_source,
            "finetune_category": args.finetune_category,
            "finetune_keep": args.finetune_keep,
            "finetune_balance": args.finetune_balance,
            "pretrain_conditions": args.pretrain_conditions,
            "config_overrides": args.set,
        },
        "architecture": "frame" if isinstance(model, FrameLM) else "gpt",
        "bits_per_frame": figures.get("val_bits_per_frame"),
        "bits_per_frame_unconditioned": figures.get("val_bits_per_frame_unconditioned"),
        "bits_per_frame_split": "val",
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    write_model_file(
        args.export,
        model,
        corpus.spec_json,
        provenance,
        dtype=args.export_dtype,
        conditioning_labels=export_labels(args, corpus),
        sampling_defaults={"guidance": args.guidance} if isinstance(model, FrameLM) else None,
    )
    log.line(f"exported {args.export}")
    return figures
