"""Trains a dance model on a prepared corpus (scripts/prepare_data.py) and exports it.

    train.py --corpus DIR --out RUN_DIR [--config tiny|demo|paper|frame-tiny|frame-demo|
             frame-paper] [--steps N] [--max-minutes M] [--resume] [--export FILE]
             [--export-dtype float32|float16] [--device cpu|cuda] [--set KEY=VALUE] ...

Two architectures over the same tokens: the flat GPT (scripts/dancelm_tools/model.py: tiny,
demo, paper) and the frame-level model (scripts/dancelm_tools/frame_model.py: frame-tiny,
frame-demo, frame-paper), whose linear location path is first fitted by ridge regression on the
train split.

Two phases, as in the paper: pretraining on every training clip with all conditioning
tokens set to `none` (or, with --pretrain-conditions, with the clips' own tokens), then
finetuning with each clip's conditioning tokens, each group dropped to `none` with
probability --cond-dropout so that unconditional use still works (--finetune-source and
--finetune-category restrict finetuning, e.g. to source aist or category dance). Each
phase has its own linear warmup and cosine decay; AdamW with weight decay on matrices only;
gradient clipping. A training sample is what the native sampler's window holds: for the
flat GPT, BOS + conditions followed by the clip's tokens from a random frame boundary,
block_size + 1 tokens; for the frame model, BOS + conditions and block_frames whole frames
from a random frame, in the canonical channel order or (half the time, --canonical-fraction)
with a random subset of joints first. Shorter clips are padded and the padding is not
scored.

Without --steps, --max-minutes sets the length: progress (for the schedules and the phase
switch) is then elapsed training time over the budget. With --steps, --max-minutes only
stops the run early. Either way the run ends with a checkpoint and, with --export, a model
file with provenance (scripts/dancelm_tools/model_file.py).

RUN_DIR gets train.log, metrics.jsonl, checkpoint.pt (the latest, for --resume), and
train.png (training and validation bits/frame). Validation during training uses
non-overlapping windows (scoring.block_token_bits); the final figure in the provenance
uses the native scorer's sliding windows (scoring.sliding_token_bits).

Several processes: `torchrun --nproc_per_node N scripts/train.py ... [--device cuda]` runs
DistributedDataParallel that trains as one process would: --batch is the global batch, drawn
by one seeded sampler and shared among the processes, the loss weighted by the frames of the
whole batch, rank 0's clock deciding the time budget, rank 0 validating and writing; a
checkpoint resumes under any number of processes (docs/TRAINING.md, "Several processes").
"""

from __future__ import annotations

import argparse
import json
import os
import sys

# Only what parsing and the output checks need: torch, the corpus and the networks are
# imported once the outputs are known to be writable (main).
from dancelm_tools.model_sizes import CONFIGS, FRAME_CONFIGS
from dancelm_tools.output_paths import check_output_file, check_run_folder
from dancelm_tools.train_options import DEFAULTS, TrainOptions


def parse_args(argv=None) -> TrainOptions:
    p = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[1:]),
    )
    p.add_argument("--corpus", required=True)
    p.add_argument("--out", required=True, help="run folder (log, checkpoint, plot)")
    p.add_argument(
        "--config",
        choices=sorted(CONFIGS) + sorted(FRAME_CONFIGS),
        default=DEFAULTS.config,
        help="flat GPT sizes (tiny, demo, paper) or frame-level model sizes "
        "(frame-tiny, frame-demo, frame-paper)",
    )
    p.add_argument(
        "--steps", type=int, default=DEFAULTS.steps, help="total steps (0: set by --max-minutes)"
    )
    p.add_argument("--max-minutes", type=float, default=DEFAULTS.max_minutes)
    p.add_argument(
        "--stop-after",
        type=int,
        default=DEFAULTS.stop_after,
        help="stop (with a checkpoint) after this step, as if interrupted",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=DEFAULTS.batch,
        help="windows a step (the global batch under torchrun)",
    )
    p.add_argument(
        "--block-size", type=int, default=DEFAULTS.block_size, help="override the config's window"
    )
    p.add_argument(
        "--block-frames",
        type=int,
        default=DEFAULTS.block_frames,
        help="frame model: override the config's window in frames",
    )
    p.add_argument(
        "--mixtures",
        type=int,
        default=DEFAULTS.mixtures,
        help="frame model: logistic components per channel (0: softmax only)",
    )
    p.add_argument(
        "--softmax",
        choices=["on", "off"],
        default=DEFAULTS.softmax,
        help="frame model: free logits over the bins (with mixtures: added to them)",
    )
    p.add_argument(
        "--linear-frames",
        type=int,
        default=DEFAULTS.linear_frames,
        help="frame model: previous frames in the linear location path (0: none)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=DEFAULTS.set,
        metavar="KEY=VALUE",
        help="override a field of the model config (e.g. dec_layer=1, n_embd=192)",
    )
    p.add_argument(
        "--no-linear-init",
        action="store_true",
        help="frame model: start the location path at the previous value instead "
        "of a ridge fit on the train split",
    )
    p.add_argument(
        "--linear-lr-scale",
        type=float,
        default=DEFAULTS.linear_lr_scale,
        help="frame model: learning-rate factor of the linear location path",
    )
    p.add_argument(
        "--canonical-fraction",
        type=float,
        default=DEFAULTS.canonical_fraction,
        help="frame model: share of training windows in canonical channel order "
        "(the others put a random subset of joints first)",
    )
    p.add_argument("--lr", type=float, default=DEFAULTS.lr)
    p.add_argument("--min-lr-fraction", type=float, default=DEFAULTS.min_lr_fraction)
    p.add_argument("--warmup-fraction", type=float, default=DEFAULTS.warmup_fraction)
    p.add_argument("--finetune-lr-scale", type=float, default=DEFAULTS.finetune_lr_scale)
    p.add_argument("--weight-decay", type=float, default=DEFAULTS.weight_decay)
    p.add_argument("--grad-clip", type=float, default=DEFAULTS.grad_clip)
    p.add_argument("--dropout", type=float, default=DEFAULTS.dropout)
    p.add_argument("--pretrain-fraction", type=float, default=DEFAULTS.pretrain_fraction)
    p.add_argument("--cond-dropout", type=float, default=DEFAULTS.cond_dropout)
    p.add_argument(
        "--all-dropout",
        type=float,
        default=DEFAULTS.all_dropout,
        help="frame models: share of conditioned windows with every condition and the beats "
        "dropped at once (what classifier-free guidance mixes with)",
    )
    p.add_argument(
        "--beat-dropout",
        type=float,
        default=DEFAULTS.beat_dropout,
        help='frame models: share of windows whose beats are trained as "no beat"',
    )
    p.add_argument(
        "--guidance",
        type=float,
        default=DEFAULTS.guidance,
        help="frame models: the guidance scale the exported file recommends "
        "(sampling_defaults.guidance; 1: none)",
    )
    p.add_argument("--finetune-source", default=DEFAULTS.finetune_source)
    p.add_argument(
        "--finetune-keep",
        type=float,
        default=DEFAULTS.finetune_keep,
        metavar="SHARE",
        help="share of the finetune's windows drawn from the other train clips (those outside "
        "--finetune-source/--finetune-category), so that their styles are not forgotten",
    )
    p.add_argument(
        "--finetune-balance",
        choices=["genre", "dancer"],
        default=DEFAULTS.finetune_balance,
        help="finetune windows shared equally among the values of this group",
    )
    p.add_argument(
        "--init-from",
        metavar="FILE",
        help="start from the weights of a checkpoint.pt or model file of the same "
        "configuration (no linear fit)",
    )
    p.add_argument(
        "--pretrain-conditions",
        action="store_true",
        help="pretrain with each clip's conditioning tokens too (with the same "
        "dropout), so that values seen only in pretraining (e.g. the genre "
        "'walk' of non-dance takes) still steer after finetuning",
    )
    p.add_argument(
        "--finetune-category",
        default=DEFAULTS.finetune_category,
        help="finetune on the train clips of this category only (e.g. dance)",
    )
    p.add_argument("--val-every", type=int, default=DEFAULTS.val_every)
    p.add_argument("--val-frames", type=int, default=0, help="validation frames (0: all)")
    p.add_argument("--log-every", type=int, default=DEFAULTS.log_every)
    p.add_argument("--ckpt-every", type=int, default=DEFAULTS.ckpt_every)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--export", help="model file to write at the end (.safetensors)")
    p.add_argument(
        "--export-dtype",
        choices=["float32", "float16"],
        default=DEFAULTS.export_dtype,
        help="storage of the exported weights (float16 halves the file)",
    )
    p.add_argument(
        "--conditioning-labels",
        metavar="FILE",
        help="display names of the conditioning values to store in the exported file "
        "(JSON; e.g. scripts/data/cmu_conditioning_labels.json)",
    )
    p.add_argument(
        "--no-final-eval", action="store_true", help="skip the final sliding-window validation"
    )
    p.add_argument(
        "--final-unconditioned",
        action="store_true",
        help="also validate with all conditions none at the end",
    )
    p.add_argument("--device", default=DEFAULTS.device, choices=["cpu", "cuda"])
    p.add_argument(
        "--threads", type=int, default=DEFAULTS.threads, help="CPU threads (0: all cores)"
    )
    p.add_argument("--compile", action="store_true", help="torch.compile the model")
    p.add_argument("--bf16", action="store_true", help="bfloat16 autocast")
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument(
        "--plain-init",
        action="store_true",
        help="GPT-2 initialisation only (no frame layout in the position embeddings)",
    )
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if not 0.0 <= args.pretrain_fraction < 1.0:
        p.error("--pretrain-fraction must be in [0, 1)")
    return TrainOptions.from_args(args)


def check_outputs(options: TrainOptions) -> None:
    """The run folder and the export, checked before torch is imported and the corpus read:
    an export into the run folder that the run will make needs only the run folder's check."""
    check_run_folder(options.out)
    if options.export:
        folder = os.path.dirname(os.path.abspath(options.export))
        if folder == os.path.abspath(options.out) and not os.path.isdir(options.out):
            return
        check_output_file(options.export, "export")


def main(argv=None) -> int:
    options = parse_args(argv)
    try:
        check_outputs(options)
        from dancelm_tools.training import train  # torch: only for a run that can write

        result = train(options)
    except (ValueError, OSError) as e:  # the corpus's DataError is a ValueError; OSError: the
        print(f"train: {e}", file=sys.stderr)  # export could not be written
        return 2
    print(json.dumps({k: v for k, v in result.items() if k != "history"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
