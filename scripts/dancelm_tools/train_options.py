"""The options of one training run, typed: what scripts/train.py's flags set (its help says
what each does; docs/TRAINING.md section 2 how they combine). Standard library only, so
that train.py parses its options and checks its outputs before torch is imported.
"""

from __future__ import annotations

import argparse
import dataclasses


@dataclasses.dataclass
class TrainOptions:
    # Data and the run folder.
    corpus: str
    out: str
    # The network.
    config: str = "tiny"
    block_size: int = 0  # flat GPT: 0 keeps the config's window
    block_frames: int | None = None  # frame model: None keeps the config's
    mixtures: int | None = None
    softmax: str | None = None  # "on", "off" or None (the config's)
    linear_frames: int | None = None
    set: list[str] = dataclasses.field(default_factory=list)  # KEY=VALUE config overrides
    no_linear_init: bool = False
    plain_init: bool = False
    init_from: str | None = None
    dropout: float = 0.1
    # Length: steps, or a time budget.
    steps: int = 0
    max_minutes: float = 0.0
    stop_after: int = 0
    # Samples.
    batch: int = 8  # the global batch under torchrun
    canonical_fraction: float = 0.5
    # The optimiser and the two phases' schedules.
    lr: float = 6e-4
    min_lr_fraction: float = 0.1
    warmup_fraction: float = 0.05
    finetune_lr_scale: float = 0.5
    linear_lr_scale: float = 0.01
    weight_decay: float = 0.1
    grad_clip: float = 1.0
    pretrain_fraction: float = 0.5
    pretrain_conditions: bool = False
    # Conditioning dropout.
    cond_dropout: float = 0.25
    all_dropout: float = 0.15
    beat_dropout: float = 0.2
    # What the finetune trains on.
    finetune_source: str | None = None
    finetune_category: str | None = None
    finetune_keep: float = 0.0
    finetune_balance: str | None = None  # "genre", "dancer" or None
    # Validation, logs, checkpoints.
    val_every: int = 200
    val_frames: int | None = None  # None: every validation frame
    log_every: int = 10
    ckpt_every: int = 200
    resume: bool = False
    no_final_eval: bool = False
    final_unconditioned: bool = False
    no_progress: bool = False
    # The exported model file.
    export: str | None = None
    export_dtype: str = "float32"
    conditioning_labels: str | None = None
    guidance: float = 1.0
    # The machine.
    device: str = "cpu"
    threads: int = 0  # 0: every core
    compile: bool = False
    bf16: bool = False
    seed: int = 0

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> TrainOptions:
        """The options of parsed flags (the parser's destinations are the field names; a
        --val-frames of 0 means every frame)."""
        values = vars(args)
        unknown = set(values) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise TypeError(f"flags without a TrainOptions field: {sorted(unknown)}")
        options = cls(**values)
        options.val_frames = options.val_frames or None
        return options

    def check(self) -> None:
        """What no flag alone can say: a run needs a length."""
        if not self.steps and not self.max_minutes:
            raise ValueError("give --steps or --max-minutes")


DEFAULTS = TrainOptions(corpus="", out="")
