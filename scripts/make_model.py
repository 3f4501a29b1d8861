"""Writes a randomly initialised dancelm model file, for tests and benchmarks.

    make_model.py --config {tiny,demo,paper,frame-tiny,frame-demo,frame-paper} --seed S
                  --out FILE [--tokenizer SPEC.json] [--dtype float32|float16]
                  [--new-format] [--root-height absolute|floor] [--contact-channels]
                  [--frame-conditions] [--beat-inputs] [--contact-head] [--guidance S]

Without --tokenizer the native tokenizer's default spec is used (with --root-height and
--contact-channels); the vocabulary size comes from the tokenizer
(dancelm_native.Tokenizer), so model and tokenizer always agree. --new-format turns on every
option of tokenizer spec version 2 and model file format version 3 (frame configs only).
"""

from __future__ import annotations

import argparse
import json
import sys

from dancelm_tools.frame_model import FRAME_CONFIGS
from dancelm_tools.model import CONFIGS
from dancelm_tools.random_model import NEW_FORMAT, make_model


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(CONFIGS) + sorted(FRAME_CONFIGS), required=True)
    p.add_argument("--dtype", choices=["float32", "float16"], default="float32")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="model file to write (.safetensors)")
    p.add_argument("--tokenizer", help="tokenizer spec JSON file (default: the default spec)")
    p.add_argument("--new-format", action="store_true", help="every option below but guidance")
    p.add_argument("--root-height", choices=["absolute", "floor"], default="absolute")
    p.add_argument("--contact-channels", action="store_true")
    for flag in ("--frame-conditions", "--beat-inputs", "--contact-head"):
        p.add_argument(flag, action="store_true", help="frame configs: format version 3 option")
    p.add_argument("--guidance", type=float, help="sampling_defaults.guidance of the file")
    args = p.parse_args(argv)
    options = dict(NEW_FORMAT) if args.new_format else {}
    if args.root_height != "absolute":
        options["root_height"] = args.root_height
    for name in ("contact_channels", "frame_conditions", "beat_inputs", "contact_head"):
        if getattr(args, name):
            options[name] = True
    if args.config not in FRAME_CONFIGS and any(
        options.get(k) for k in ("contact_channels", "frame_conditions", "beat_inputs")
    ):
        p.error("contact channels, frame conditions and beat inputs need a frame config")
    if args.contact_head and args.tokenizer is None:
        options["contact_channels"] = True
    spec = None
    if args.tokenizer:
        with open(args.tokenizer, encoding="utf-8") as f:
            spec = f.read()
        json.loads(spec)  # a clear error for a file that is not JSON
    model = make_model(
        args.config,
        args.seed,
        args.out,
        spec,
        dtype=args.dtype,
        guidance=args.guidance,
        **options,
    )
    print(
        f"wrote {args.out}: {args.config}, {model.num_params():,} parameters, seed {args.seed}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
