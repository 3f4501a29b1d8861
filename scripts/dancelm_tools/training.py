"""Training of a dance model on a prepared corpus, and its export (the logic behind
scripts/train.py, whose help and docs/TRAINING.md section 2 describe the phases, the samples,
the schedules and the run folder): train(options) runs it in named steps (start_processes,
TrainingData.load, resume_state, build_model, make_samplers, TrainingLoop, export), with the
options typed (train_options.TrainOptions); validate, init_weights, balanced_weights and
config_settings are its parts that tests and benchmarks use.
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
from dancelm_tools.train_options import TrainOptions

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


def lr_at(progress: float, options: TrainOptions) -> tuple[float, str]:
    """Learning rate and phase at overall progress 0..1 (two phases, each warmup+cosine)."""
    split = options.pretrain_fraction
    if progress < split:
        phase, p, peak = "pretrain", progress / split, options.lr
    else:
        phase = "finetune"
        p = (progress - split) / max(1e-9, 1.0 - split)
        peak = options.lr * (options.finetune_lr_scale if split > 0 else 1.0)
    warm = options.warmup_fraction
    if p < warm:
        return peak * (p / warm), phase
    q = min(1.0, (p - warm) / max(1e-9, 1.0 - warm))
    low = peak * options.min_lr_fraction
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


def setup_threads(options: TrainOptions) -> None:
    if options.device == "cpu":
        # torch.get_num_threads() may start at 1 (seen with this PyTorch build): use every
        # core unless told.
        torch.set_num_threads(options.threads or os.cpu_count() or 1)


def make_optimizer(model, options: TrainOptions) -> torch.optim.Optimizer:
    """AdamW, weight decay on matrices only. The frame model's linear location path gets
    its own group: no decay, and --linear-lr-scale times the learning rate (lr_scale)."""
    linear = {id(p) for p in linear_path_parameters(model)} if isinstance(model, FrameLM) else set()
    params = [(n, p) for n, p in model.named_parameters() if id(p) not in linear]
    decay = [p for n, p in params if p.dim() >= 2]
    no_decay = [p for n, p in params if p.dim() < 2]
    groups = [
        {"params": decay, "weight_decay": options.weight_decay, "lr_scale": 1.0},
        {"params": no_decay, "weight_decay": 0.0, "lr_scale": 1.0},
    ]
    if linear:
        groups.append(
            {
                "params": linear_path_parameters(model),
                "weight_decay": 0.0,
                "lr_scale": options.linear_lr_scale,
            }
        )
    return torch.optim.AdamW(groups, lr=options.lr, betas=(0.9, 0.95), eps=1e-8)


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


def build_model(options: TrainOptions, corpus: Corpus, train_clips: list[dict], log) -> tuple:
    """(model, its config, window in frames) for --config: a flat GPT (CONFIGS) or a
    frame-level model (FRAME_CONFIGS), initialised as the options say."""
    tok = corpus.tokenizer
    torch.manual_seed(options.seed)
    if options.config in FRAME_CONFIGS:
        overrides = {"dropout": options.dropout}
        for key in ("block_frames", "mixtures", "linear_frames"):
            if getattr(options, key) is not None:
                overrides[key] = getattr(options, key)
        if options.softmax is not None:
            overrides["softmax"] = options.softmax == "on"
        overrides.update(config_settings(options.set, FrameConfig))
        cfg = frame_config_for(
            options.config, tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
        )
        model = FrameLM(cfg, contact_channels=2 if tok.contact_channels else 0)
        if cfg.linear_frames and not options.no_linear_init and not options.init_from:
            fit = fit_linear_paths(model, [corpus.frame_bins(c) for c in train_clips])
            log.line(
                f"linear location path fitted by ridge on {fit['frames']:,} train frames "
                f"(median logistic scale {fit['median_scale_bins']:.2f} bins)"
            )
        return model, cfg, cfg.block_frames
    overrides = {"dropout": options.dropout}
    if options.block_size:
        overrides["block_size"] = options.block_size
    overrides.update(config_settings(options.set, GPTConfig))
    cfg = config_for(options.config, tok.vocab_size, **overrides)
    model = GPT(cfg)
    if not options.plain_init:
        init_frame_layout(model, tok.prefix_length, tok.tokens_per_frame, tok.bins, options.seed)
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


def batch_loss(
    model_fwd, sampler, options: TrainOptions, conditioned: bool, device, tpf: int, world=None
):
    """(loss to minimise, its bits/frame) of one training batch, either architecture.

    The sampler draws the global batch (--batch windows) and this process scores its rows
    (world.shard). The loss is the summed nats over the frame (or token) count of the whole
    global batch, times the process count since DistributedDataParallel averages the
    processes' gradients: so N processes compute the one-process gradient, and the
    bits/frame returned is the global batch's on every process."""
    world = world or World()
    drawn = sampler.batch(options.batch, conditioned, options.cond_dropout)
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


@dataclasses.dataclass
class TrainingData:
    """The corpus and its clips as the run uses them: the train and val splits, and the
    finetune's clips (those of --finetune-source/--finetune-category, then with
    --finetune-keep the other train clips)."""

    corpus: Corpus
    train_clips: list[dict]
    val_clips: list[dict]
    finetune_clips: list[dict]
    kept_clips: list[dict]

    @classmethod
    def load(cls, options: TrainOptions) -> TrainingData:
        corpus = Corpus(options.corpus)
        train_clips = corpus.split("train")

        def finetuned(c):
            return options.finetune_source in (None, c["source"]) and (
                options.finetune_category in (None, c.get("category"))
            )

        finetune_clips = [c for c in train_clips if finetuned(c)]
        kept = [c for c in train_clips if not finetuned(c)] if options.finetune_keep > 0 else []
        if not finetune_clips:
            raise DataError(
                f"{options.corpus}: no train clips from source '{options.finetune_source}'"
                f" and category '{options.finetune_category}'"
            )
        return cls(corpus, train_clips, corpus.split("val"), finetune_clips, kept)


@dataclasses.dataclass
class Progress:
    """Where a run stands: steps done, training seconds, the logged records."""

    step: int = 0
    elapsed: float = 0.0
    history: list[dict] = dataclasses.field(default_factory=list)


class Schedule:
    """The run's length: --steps, or the --max-minutes budget of training time."""

    def __init__(self, options: TrainOptions):
        self.steps = options.steps
        self.budget_s = options.max_minutes * 60.0 if options.max_minutes else None
        self.stop_after = options.stop_after

    def progress(self, p: Progress) -> float:
        """0..1 over the run: for the learning rate, the phase, and the end."""
        return p.step / self.steps if self.steps else p.elapsed / self.budget_s

    def out_of_time(self, p: Progress) -> bool:
        return self.budget_s is not None and p.elapsed >= self.budget_s

    def stopping(self, p: Progress) -> bool:
        """--stop-after: stop as if interrupted (with a checkpoint)."""
        return bool(self.stop_after) and p.step >= self.stop_after


class Clock:
    """Training time: the wall time between steps, less validation and checkpoints (after
    them the clock restarts), rank 0's under torchrun so that every process sees the same
    schedule and stop."""

    def __init__(self, progress: Progress, world: World):
        self.progress, self.world = progress, world
        self.restart()

    def restart(self) -> None:
        self.t_last = time.time()

    def tick(self) -> None:
        now = time.time()
        self.progress.elapsed += now - self.t_last
        self.t_last = now
        self.progress.elapsed = self.world.from_main(self.progress.elapsed)


def start_processes(options: TrainOptions) -> tuple:
    """(device, world): the device of this process, and the one process or this one of
    torchrun's (distributed.py); a global batch too small for the processes fails here."""
    device = torch.device(options.device)
    if options.device == "cuda":
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        device = torch.device("cuda", local)
    world = World.start(device)
    world.rows(options.batch)
    setup_threads(options)
    return device, world


def resume_state(options: TrainOptions, world: World, log: Log) -> dict | None:
    """--resume: the run folder's checkpoint (rank 0's file, so the folder need not be
    shared), or None; a flag that differs from the checkpoint's is logged."""
    path = os.path.join(options.out, CHECKPOINT)
    state = None
    if world.main and options.resume and os.path.exists(path):
        state = torch.load(path, map_location="cpu", weights_only=False)
    state = world.object_from_main(state)
    if state is not None:
        saved = state["args"]
        for key in ("config", "steps", "max_minutes", "batch", "lr", "seed", "pretrain_fraction"):
            if getattr(options, key) != saved.get(key):
                log.line(f"resume: --{key} {getattr(options, key)} replaces {saved.get(key)}")
    return state


def make_samplers(options: TrainOptions, data: TrainingData, model, cfg) -> tuple:
    """(pretrain, finetune) samplers of the architecture's windows. One seed for every
    process: each draws the whole global batch and keeps its rows."""
    if isinstance(model, FrameLM):

        def make(clips, seed):
            return FrameSampler(
                data.corpus,
                clips,
                cfg.block_frames,
                seed,
                options.canonical_fraction,
                all_dropout=options.all_dropout,
                beat_dropout=options.beat_dropout,
            )
    else:

        def make(clips, seed):
            return Sampler(data.corpus, clips, cfg.block_size, seed)

    pre = make(data.train_clips, options.seed * 1000)
    fine = make(data.finetune_clips + data.kept_clips, options.seed * 1000 + 500)
    fine.weights = finetune_weights(
        data.finetune_clips, data.kept_clips, options.finetune_keep, options.finetune_balance
    )
    return pre, fine


def restore(state: dict, model, optimizer, samplers: tuple, log: Log, path: str) -> Progress:
    """The weights, optimiser, sampler and torch random states and progress of a checkpoint."""
    pre, fine = samplers
    model.load_state_dict(state["model"])
    optimizer.load_state_dict(state["optimizer"])
    pre.rng.bit_generator.state = state["rng"]["pretrain"]
    fine.rng.bit_generator.state = state["rng"]["finetune"]
    torch.set_rng_state(state["rng"]["torch"])
    progress = Progress(state["step"], state["elapsed"], state["history"])
    log.line(
        f"resumed from {path} at step {progress.step} ({progress.elapsed / 60:.1f} min trained)"
    )
    return progress


def training_forward(model, options: TrainOptions, world: World, device):
    """The model as the steps call it: compiled with --compile, wrapped for
    DistributedDataParallel under torchrun."""
    fwd = model
    if options.compile:
        fwd = torch.compile(model)
    if world.distributed:
        from torch.nn.parallel import DistributedDataParallel as DDP

        fwd = DDP(fwd, device_ids=[device.index] if device.type == "cuda" else None)
    return fwd


def checkpoint_state(
    options: TrainOptions, data: TrainingData, model, optimizer, samplers, p: Progress
) -> dict:
    pre, fine = samplers
    return {
        "model": model.state_dict(),
        "optimizer": optimizer.state_dict(),
        "step": p.step,
        "elapsed": p.elapsed,
        "history": p.history,
        "args": dataclasses.asdict(options),
        "rng": {
            "pretrain": pre.rng.bit_generator.state,
            "finetune": fine.rng.bit_generator.state,
            "torch": torch.get_rng_state(),
        },
        "tokenizer": data.corpus.spec_json,
    }


@dataclasses.dataclass
class TrainingLoop:
    """The steps of a run, each followed by what is due: a log record (every --log-every),
    a validation (--val-every) and a checkpoint (--ckpt-every), all three after the last
    step. Logging, validation and checkpoints are rank 0's."""

    options: TrainOptions
    data: TrainingData
    world: World
    device: torch.device
    log: Log
    model: torch.nn.Module
    fwd: torch.nn.Module  # the model as called: compiled, or wrapped for torchrun
    optimizer: torch.optim.Optimizer
    samplers: tuple  # (pretrain, finetune)
    window_frames: int

    def __post_init__(self):
        self.tpf = self.data.corpus.tokenizer.tokens_per_frame
        self.schedule = Schedule(self.options)
        self.autocast = (
            torch.autocast(self.device.type, dtype=torch.bfloat16)
            if self.options.bf16
            else torch.autocast(self.device.type, enabled=False)
        )
        self.window_bits, self.window_n = 0.0, 0  # training bits since the last log record

    def run(self, p: Progress) -> str:
        """Trains from `p` on until the run's end; returns why it stopped (done, max-minutes,
        stop-after)."""
        from tqdm import tqdm

        o, schedule = self.options, self.schedule
        bar = tqdm(
            total=o.steps or int(schedule.budget_s),
            initial=p.step if o.steps else int(p.elapsed),
            unit="step" if o.steps else "s",
            disable=not self.world.main or o.no_progress,
            desc="training",
        )
        self.model.train()
        self.clock = Clock(p, self.world)
        stop_reason = "done"
        while True:
            if schedule.progress(p) >= 1.0:
                break
            if schedule.out_of_time(p):
                stop_reason = "max-minutes"
                break
            lr, phase, bpf = self.step(p)
            if o.steps:
                bar.update(1)
            else:
                bar.n = min(int(p.elapsed), int(schedule.budget_s))
                bar.refresh()
            bar.set_postfix(phase=phase, bpf=f"{bpf:.1f}", lr=f"{lr:.1e}")
            stopping = schedule.stopping(p)
            last = schedule.progress(p) >= 1.0 or stopping or schedule.out_of_time(p)
            if self.world.main:
                self.after_step(p, lr, phase, last)
            if stopping:
                stop_reason = "stop-after"
                break
        bar.close()
        return stop_reason

    def step(self, p: Progress) -> tuple:
        """One optimiser step at the schedule's learning rate and phase: (lr, phase, the
        batch's bits/frame)."""
        lr, phase = lr_at(self.schedule.progress(p), self.options)
        for g in self.optimizer.param_groups:
            g["lr"] = lr * g.get("lr_scale", 1.0)
        pre, fine = self.samplers
        with self.autocast:
            loss, bpf = batch_loss(
                self.fwd,
                pre if phase == "pretrain" else fine,
                self.options,
                phase == "finetune" or self.options.pretrain_conditions,
                self.device,
                self.tpf,
                self.world,
            )
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.grad_norm = torch.nn.utils.clip_grad_norm_(
            self.model.parameters(), self.options.grad_clip
        )
        self.optimizer.step()
        p.step += 1
        self.clock.tick()
        self.window_bits += bpf
        self.window_n += 1
        return lr, phase, bpf

    def after_step(self, p: Progress, lr: float, phase: str, last: bool) -> None:
        o = self.options
        if p.step % o.log_every == 0 or last:
            self.log_record(p, lr, phase)
        if self.data.val_clips and (p.step % o.val_every == 0 or last):
            self.validation(p, phase)
            self.clock.restart()  # validation time is not training time
        if p.step % o.ckpt_every == 0 or last:
            state = checkpoint_state(o, self.data, self.model, self.optimizer, self.samplers, p)
            save_checkpoint(os.path.join(o.out, CHECKPOINT), state)
            plot(p.history, os.path.join(o.out, "train.png"))
            self.clock.restart()

    def log_record(self, p: Progress, lr: float, phase: str) -> None:
        """The mean training bits/frame since the last record, and the throughput: frames
        (and tokens, separators included) of the global batch's windows a second."""
        frames_per_step = self.options.batch * self.window_frames
        tokens_per_step = frames_per_step * self.tpf
        rec = {
            "step": p.step,
            "phase": phase,
            "lr": lr,
            "train_bpf": self.window_bits / self.window_n,
            "grad_norm": float(self.grad_norm),
            "elapsed_s": p.elapsed,
            "tokens_per_s": tokens_per_step * p.step / max(p.elapsed, 1e-9),
            "frames_per_s": frames_per_step * p.step / max(p.elapsed, 1e-9),
        }
        p.history.append(rec)
        self.log.metric(rec)
        self.log.line(
            f"step {p.step} {phase} lr {lr:.2e} train {rec['train_bpf']:.2f} bits/frame "
            f"grad {rec['grad_norm']:.2f} ({rec['tokens_per_s']:.0f} tokens/s, "
            f"{rec['frames_per_s']:.0f} frames/s)"
        )
        self.window_bits, self.window_n = 0.0, 0

    def validation(self, p: Progress, phase: str) -> None:
        """Validation bits/frame (non-overlapping windows), with the phase's conditioning."""
        t0 = time.time()
        vb = validate(
            self.model,
            self.data.corpus,
            self.data.val_clips,
            phase == "finetune",
            self.device,
            self.options.val_frames,
        )
        rec = {"step": p.step, "phase": phase, "val_bpf": vb, "elapsed_s": p.elapsed}
        p.history.append(rec)
        self.log.metric(rec)
        self.log.line(
            f"step {p.step} validation {vb:.2f} bits/frame ({phase} conditioning, "
            f"{time.time() - t0:.1f} s)"
        )


def log_start(
    log: Log, options: TrainOptions, data: TrainingData, model, cfg, window_frames, device, world
) -> None:
    train_clips = data.train_clips
    log.line(
        f"config {options.config}: {model.num_params():,} parameters, window "
        f"{window_frames} frames, vocab {cfg.vocab_size}; {len(train_clips)} train clips "
        f"({sum(c['frames'] for c in train_clips):,} frames), {len(data.val_clips)} val "
        f"clips; device {device}, threads {torch.get_num_threads()}, compile "
        f"{options.compile}, bf16 {options.bf16}; {world.size} process(es), global batch "
        f"{options.batch} windows"
    )


def train(options: TrainOptions) -> dict:
    """Runs the training the options describe, step by step below; returns steps, elapsed_s,
    stop, parameters and history (and, with --export, the final validation figures)."""
    options.check()
    device, world = start_processes(options)
    os.makedirs(options.out, exist_ok=True)
    log = Log(options.out, world.main)
    data = TrainingData.load(options)
    export_labels(options, data.corpus)  # a bad labels file fails now, not after the training
    state = resume_state(options, world, log)

    quiet = Log(options.out, False)  # a resumed run does not log the linear fit again
    model, cfg, window_frames = build_model(
        options, data.corpus, data.train_clips, log if state is None else quiet
    )
    if options.init_from and state is None:
        init_weights(model, options.init_from)
        log.line(f"weights from {options.init_from}")
    model = model.to(device)
    optimizer = make_optimizer(model, options)
    samplers = make_samplers(options, data, model, cfg)
    progress = Progress()
    if state is not None:
        path = os.path.join(options.out, CHECKPOINT)
        progress = restore(state, model, optimizer, samplers, log, path)
    if not world.main:
        # Dropout masks of their own on the other processes (rank 0 keeps the one-process
        # stream): with dropout > 0 a run matches one process in distribution only.
        seed = np.random.SeedSequence([options.seed, world.rank, progress.step])
        torch.manual_seed(int(seed.generate_state(1)[0]))
    fwd = training_forward(model, options, world, device)
    if world.main:
        log_start(log, options, data, model, cfg, window_frames, device, world)

    loop = TrainingLoop(
        options, data, world, device, log, model, fwd, optimizer, samplers, window_frames
    )
    stop_reason = loop.run(progress)

    main = world.main
    world.close()  # before the export, which only rank 0 does, however long it takes
    result = {
        "steps": progress.step,
        "elapsed_s": progress.elapsed,
        "stop": stop_reason,
        "parameters": model.num_params(),
        "history": progress.history,
    }
    if main:
        log.line(
            f"stopped at step {progress.step} ({stop_reason}), {progress.elapsed / 60:.1f} min"
        )
        if options.export:
            result.update(
                export(model, data.corpus, options, progress.step, progress.elapsed, log, device)
            )
    return result


def export_labels(options: TrainOptions, corpus: Corpus) -> dict | None:
    """--conditioning-labels, checked against the corpus's conditioning values."""
    if not options.conditioning_labels:
        return None
    return condition_labels.load(
        options.conditioning_labels, conditioning_of(json.loads(corpus.spec_json))
    )


def export(
    model, corpus: Corpus, options: TrainOptions, step: int, elapsed: float, log: Log, device
) -> dict:
    """Writes the model file with provenance; returns the final validation figures."""
    model.eval()
    val_clips = corpus.split("val")
    figures = {}
    if val_clips and not options.no_final_eval:
        t0 = time.time()
        figures["val_bits_per_frame"] = validate(
            model, corpus, val_clips, True, device, None, sliding=True
        )
        if options.final_unconditioned:
            figures["val_bits_per_frame_unconditioned"] = validate(
                model, corpus, val_clips, False, device, None, sliding=True
            )
        log.line(
            f"final validation (sliding windows, as `dancelm score`): "
            f"{figures['val_bits_per_frame']:.2f} bits/frame conditioned"
            + (
                f", {figures['val_bits_per_frame_unconditioned']:.2f} unconditioned"
                if options.final_unconditioned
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
        "config": options.config,
        "parameters": model.num_params(),
        "steps": step,
        "batch": options.batch,
        "wall_time_s": round(elapsed, 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip()
        + f", {torch.get_num_threads()} threads, device {options.device}",
        "torch": torch.__version__,
        "seed": options.seed,
        "data": {
            "corpus": os.path.abspath(corpus.folder),
            "sources": index["sources"],
            "frames": index["frames"],
            "fps": index["fps"],
            "val_clips": [c["name"] for c in val_clips],
        },
        "training": {
            "pretrain_fraction": options.pretrain_fraction,
            "cond_dropout": options.cond_dropout,
            "all_dropout": options.all_dropout,
            "beat_dropout": options.beat_dropout,
            "lr": options.lr,
            "finetune_lr_scale": options.finetune_lr_scale,
            "weight_decay": options.weight_decay,
            "dropout": options.dropout,
            "finetune_source": options.finetune_source,
            "finetune_category": options.finetune_category,
            "finetune_keep": options.finetune_keep,
            "finetune_balance": options.finetune_balance,
            "pretrain_conditions": options.pretrain_conditions,
            "config_overrides": options.set,
        },
        "architecture": "frame" if isinstance(model, FrameLM) else "gpt",
        "bits_per_frame": figures.get("val_bits_per_frame"),
        "bits_per_frame_unconditioned": figures.get("val_bits_per_frame_unconditioned"),
        "bits_per_frame_split": "val",
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    write_model_file(
        options.export,
        model,
        corpus.spec_json,
        provenance,
        dtype=options.export_dtype,
        conditioning_labels=export_labels(options, corpus),
        sampling_defaults={"guidance": options.guidance} if isinstance(model, FrameLM) else None,
    )
    log.line(f"exported {options.export}")
    return figures
