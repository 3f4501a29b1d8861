"""Writes a randomly initialised dancelm model file, for tests and benchmarks.

    make_model.py --config {tiny,demo,paper,frame-tiny,frame-demo,frame-paper} --seed S
                  --out FILE [--tokenizer SPEC.json] [--dtype float32|float16]

Without --tokenizer the native tokenizer's default spec is used; the vocabulary size comes
from the tokenizer (dancelm_native.Tokenizer), so model and tokenizer always agree.
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys

import torch

from frame_model import FRAME_CONFIGS, FrameLM, frame_config_for
from model import CONFIGS, GPT, config_for
from model_file import write_model_file


def make_model(config: str, seed: int, out: str, tokenizer_json: str | None = None,
               dtype: str = "float32", **overrides):
    import dancelm_native

    if tokenizer_json is None:
        tokenizer_json = dancelm_native.default_spec_json()
    tok = dancelm_native.Tokenizer(tokenizer_json)
    torch.manual_seed(seed)
    if config in FRAME_CONFIGS:
        model = FrameLM(frame_config_for(config, tok.vocab_size, tok.channels, tok.bins,
                                         tok.prefix_length, **overrides))
    else:
        model = GPT(config_for(config, tok.vocab_size, **overrides))
    provenance = {
        "kind": "random initialisation (untrained)",
        "config": config,
        "seed": seed,
        "steps": 0,
        "data": None,
        "bits_per_frame": None,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "writer": "scripts/make_model.py",
    }
    write_model_file(out, model, tokenizer_json, provenance, dtype=dtype)
    return model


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
    print(f"wrote {args.out}: {args.config}, {model.num_params():,} parameters, seed {args.seed}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
