"""Writes a randomly initialised dancelm model file, for tests and benchmarks.

    make_model.py --config {tiny,demo,paper} --seed S --out FILE [--tokenizer SPEC.json]

Without --tokenizer the native tokenizer's default spec is used; the vocabulary size comes
from the tokenizer (dancelm_native.Tokenizer), so model and tokenizer always agree.
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys

import torch

from model import CONFIGS, GPT, config_for
from model_file import write_model_file


def make_model(config: str, seed: int, out: str, tokenizer_json: str | None = None,
               **overrides) -> GPT:
    import dancelm_native

    if tokenizer_json is None:
        tokenizer_json = dancelm_native.default_spec_json()
    vocab = dancelm_native.Tokenizer(tokenizer_json).vocab_size
    torch.manual_seed(seed)
    model = GPT(config_for(config, vocab, **overrides))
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
    write_model_file(out, model, tokenizer_json, provenance)
    return model


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(CONFIGS), required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="model file to write (.safetensors)")
    p.add_argument("--tokenizer", help="tokenizer spec JSON file (default: the default spec)")
    args = p.parse_args(argv)
    spec = None
    if args.tokenizer:
        with open(args.tokenizer, encoding="utf-8") as f:
            spec = f.read()
        json.loads(spec)  # a clear error for a file that is not JSON
    model = make_model(args.config, args.seed, args.out, spec)
    print(f"wrote {args.out}: {args.config}, {model.num_params():,} parameters, seed {args.seed}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
