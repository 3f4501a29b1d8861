"""Writes a randomly initialised dancelm model file, for tests and benchmarks.

    make_model.py --config {tiny,demo,paper,frame-tiny,frame-demo,frame-paper} --seed S
                  --out FILE [--tokenizer SPEC.json] [--dtype float32|float16]

Without --tokenizer the native tokenizer's default spec is used; the vocabulary size comes
from the tokenizer (dancelm_native.Tokenizer), so model and tokenizer always agree.
"""

from __future__ import annotations

import argparse
import json
import sys

from dancelm_tools.frame_model import FRAME_CONFIGS
from dancelm_tools.model import CONFIGS
from dancelm_tools.random_model import make_model


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(CONFIGS) + sorted(FRAME_CONFIGS), required=True)
    p.add_argument("--dtype", choices=["float32", "float16"], default="float32")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="model file to write (.safetensors)")
    p.add_argument("--tokenizer", help="tokenizer spec JSON file (default: the default spec)")
    args = p.parse_args(argv)
    spec = None
    if args.tokenizer:
        with open(args.tokenizer, encoding="utf-8") as f:
            spec = f.read()
        json.loads(spec)  # a clear error for a file that is not JSON
    model = make_model(args.config, args.seed, args.out, spec, dtype=args.dtype)
    print(
        f"wrote {args.out}: {args.config}, {model.num_params():,} parameters, seed {args.seed}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
