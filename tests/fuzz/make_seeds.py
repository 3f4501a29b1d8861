"""Builds the seed corpora of the libFuzzer harnesses from real files, at run time.

    make_seeds.py --out DIR [--shared-data DIR]

writes DIR/<harness>/ for each harness (fuzz_bvh, fuzz_generate, fuzz_mapping,
fuzz_model_file, fuzz_text, fuzz_wav). Seeds are made small (a few frames, a few kilobytes)
so that the fuzzers run fast:

- fuzz_bvh: the hierarchy and first frames of the shared CMU takes (cmu/, and one take of
  each convention in cmu_general/), the project's BVH fixtures, and SMPL-skeleton files
  written by write_bvh;
- fuzz_model_file: tiny models (1-2 layers, 4 wide) that carry the bundled model's
  metadata (its tokenizer spec, conditioning and provenance), in F32, F16 and BF16, and the
  bundled model's own header without its data; frame-level models (format version 2,
  `architecture` "frame") written by dancelm_tools.model_file as train.py exports them, with
  conditioning_labels: config frame-tiny in float32 and float16 storage (and its header
  alone), and frame-tiny narrowed to a few kilobytes (mixture head with the linear path,
  softmax head without it) so that most mutants stay small and fast;
- fuzz_mapping: humanoid skeletons (SMPL's proportions; Mixamo-, VRoid- and side-suffixed
  names from the harness's word table, read from fuzz_mapping.cpp; with and without collars,
  legs, twist and IK bones; in centimetres and millimetres) in the harness's byte layout;
- fuzz_text: the text form of the first frames of the shared CMU takes, and of a clip at
  rest, under the harness's tokenizer spec (TEXT_CONDITIONS, as in fuzz_text_spec.h);
- fuzz_wav: a fraction of a second of synthesised drums and of a tonal track
  (dancelm_tools.synth_audio; at most 16 KB each, fuzz.sh's max_len), as WAV in every
  encoding the reader supports (PCM 8/16/24/32 bit, float 32/64 bit), plain and
  WAVE_FORMAT_EXTENSIBLE, mono and stereo, and a file with a LIST chunk before the format
  and an odd-sized chunk (its pad byte).
- fuzz_generate: fixed pseudo-random bytes (its input is read by FuzzedDataProvider).

Nothing of the shared data is copied into the project: the seeds live in the build folder.
Without the shared data the seeds made from the fixtures and the bundled model remain.
Needs the native module and scripts/ (PYTHONPATH=build:scripts), numpy and torch.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import re
import struct
import sys

import numpy as np
import torch

import dancelm_native as dn
from dancelm_tools import synth_audio
from dancelm_tools.frame_model import FrameLM, frame_config_for
from dancelm_tools.model_file import write_model_file

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
BUNDLED_MODEL = REPO_ROOT / "addon" / "dancelm" / "models" / "demo.safetensors"
FIXTURES = REPO_ROOT / "tests" / "fixtures"

# fuzz_text's spec (tests/fuzz/fuzz_text_spec.h): the default one with these conditions; its
# first input byte b picks the bin count as 2 + 2b, so 127 is the default 256 bins.
TEXT_CONDITIONS = {
    "dancer": ["none", "cmu5", "cmu60", "cmu61", "cmu94", "cmu131"],
    "genre": ["none", "indian", "mj_style", "modern", "salsa"],
    "music": ["none", "mBR0"],
    "source": ["none", "cmu", "aist"],
}
TEXT_BINS_BYTE = 127

BVH_FRAMES = 3  # frames kept from each take
TEXT_FRAMES = 3


def bvh_head(text: str, frames: int) -> str:
    """The hierarchy and the first `frames` frame lines of a BVH text, 'Frames:' adjusted."""
    lines = text.splitlines(keepends=True)
    for k, line in enumerate(lines):
        if line.strip().startswith("Frames"):
            frame_time = lines[k + 1]
            body = [ln for ln in lines[k + 2 :] if ln.strip()][:frames]
            newline = "\r\n" if line.endswith("\r\n") else "\n"
            return "".join(lines[:k]) + f"Frames: {len(body)}{newline}" + frame_time + "".join(body)
    raise ValueError("no 'Frames:' line")


def shared_takes(shared: pathlib.Path) -> list[pathlib.Path]:
    """Every take in cmu/, and the first take of each convention in cmu_general/."""
    takes = sorted((shared / "cmu").glob("*.bvh"))
    manifest = shared / "cmu_general_manifest.tsv"
    if manifest.is_file():
        seen = set()
        with open(manifest, encoding="utf-8", newline="") as f:
            for row in csv.DictReader(f, delimiter="\t"):
                path = shared / "cmu_general" / row["file"]
                if row["skeleton"] not in seen and path.is_file():
                    seen.add(row["skeleton"])
                    takes.append(path)
    return takes


def write(path: pathlib.Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def bvh_seeds(out: pathlib.Path, takes: list[pathlib.Path]) -> int:
    n = 0
    for take in takes:
        write(
            out / f"{take.stem}.head.bvh",
            bvh_head(take.read_text(encoding="utf-8", errors="replace"), BVH_FRAMES).encode(),
        )
        n += 1
    for fixture in sorted(FIXTURES.glob("*.bvh")):
        write(out / fixture.name, fixture.read_bytes())
        n += 1
    # SMPL-skeleton files as write_bvh writes them: from a real take, and a clip at rest.
    clips = {"rest": dn.Clip(30.0, np.zeros((2, 3)), np.zeros((2, 24, 3)))}
    if takes:
        clips[takes[0].stem] = dn.read_bvh(str(takes[0])).slice(0, BVH_FRAMES)
    for name, clip in clips.items():
        path = out / f"{name}.smpl.bvh"
        path.parent.mkdir(parents=True, exist_ok=True)
        dn.write_bvh(clip, str(path))
        n += 1
    return n


# --- model files ----------------------------------------------------------------------------


def safetensors_bytes(tensors: dict[str, tuple[str, list[int], bytes]], metadata: dict) -> bytes:
    """A safetensors file: tensors name -> (dtype, shape, raw little-endian bytes)."""
    header, data = {"__metadata__": metadata}, b""
    for name, (dtype, shape, raw) in tensors.items():
        header[name] = {
            "dtype": dtype,
            "shape": shape,
            "data_offsets": [len(data), len(data) + len(raw)],
        }
        data += raw
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)  # as the safetensors package pads it
    return struct.pack("<Q", len(text)) + text + data


def tensor_shapes(config: dict) -> dict[str, list[int]]:
    """Names and shapes of the GPT's tensors (docs/FORMAT.md, "Tensors")."""
    c = config["n_embd"]
    shapes = {
        "transformer.wte.weight": [config["vocab_size"], c],
        "transformer.wpe.weight": [config["block_size"], c],
    }
    for i in range(config["n_layer"]):
        p = f"transformer.h.{i}."
        shapes.update(
            {
                p + "ln_1.weight": [c],
                p + "ln_1.bias": [c],
                p + "attn.c_attn.weight": [3 * c, c],
                p + "attn.c_attn.bias": [3 * c],
                p + "attn.c_proj.weight": [c, c],
                p + "attn.c_proj.bias": [c],
                p + "ln_2.weight": [c],
                p + "ln_2.bias": [c],
                p + "mlp.c_fc.weight": [4 * c, c],
                p + "mlp.c_fc.bias": [4 * c],
                p + "mlp.c_proj.weight": [c, 4 * c],
                p + "mlp.c_proj.bias": [c],
            }
        )
    shapes["transformer.ln_f.weight"] = [c]
    shapes["transformer.ln_f.bias"] = [c]
    return shapes


def encode(values: np.ndarray, dtype: str) -> bytes:
    values = values.astype("<f4")
    if dtype == "F32":
        return values.tobytes()
    if dtype == "F16":
        return values.astype("<f2").tobytes()
    return (values.view("<u4") >> 16).astype("<u2").tobytes()  # BF16: the high half


def tiny_model(metadata: dict, n_layer: int, dtype: str, seed: int) -> bytes:
    spec = metadata["tokenizer"]
    config = {
        "vocab_size": dn.Tokenizer(spec).vocab_size,
        "block_size": 16,
        "n_layer": n_layer,
        "n_head": 2,
        "n_embd": 4,
    }
    rng = np.random.default_rng(seed)
    tensors = {
        name: (dtype, shape, encode(rng.normal(0, 0.1, size=shape), dtype))
        for name, shape in tensor_shapes(config).items()
    }
    return safetensors_bytes(tensors, {**metadata, "model_config": json.dumps(config)})


def bundled_metadata() -> tuple[dict, bytes]:
    """The bundled model's __metadata__ and its raw header (length prefix included)."""
    with open(BUNDLED_MODEL, "rb") as f:
        (length,) = struct.unpack("<Q", f.read(8))
        header = f.read(length)
    return json.loads(header)["__metadata__"], struct.pack("<Q", length) + header


def model_seeds(out: pathlib.Path) -> int:
    metadata, header = bundled_metadata()
    default = {
        **metadata,
        "tokenizer": dn.default_spec_json(),
        "conditioning": json.dumps({g: ["none"] for g in TEXT_CONDITIONS}),
        "provenance": json.dumps({"kind": "fuzz seed"}),
    }
    n = 0
    for name, meta in (("bundled", metadata), ("default", default)):
        for n_layer, dtype in ((1, "F32"), (2, "F16"), (1, "BF16")):
            write(
                out / f"{name}_tiny_{n_layer}layer_{dtype}.safetensors",
                tiny_model(meta, n_layer, dtype, n),
            )
            n += 1
    write(out / "bundled_header_only.safetensors", header)
    return n + 1


# Frame-level models: frame-tiny as it is (about 0.5 MB in float32), and narrowed so that a
# seed is a few kilobytes and the fuzzer runs fast on it (FrameConfig fields as overrides).
FRAME_SEEDS = {
    "frame_tiny_F32": ("float32", {}),
    "frame_tiny_F16": ("float16", {}),
    "frame_narrow_mixtures_F16": (
        "float16",
        dict(
            block_frames=4,
            n_layer=1,
            n_head=1,
            n_embd=2,
            bin_embd=1,
            dec_layer=1,
            dec_head=1,
            dec_embd=2,
            mixtures=2,
            linear_frames=1,
        ),
    ),
    "frame_narrow_softmax_F32": (
        "float32",
        dict(
            block_frames=4,
            n_layer=1,
            n_head=1,
            n_embd=2,
            bin_embd=1,
            dec_layer=1,
            dec_head=1,
            dec_embd=2,
            mixtures=0,
            softmax=True,
            linear_frames=0,
        ),
    ),
}
FRAME_LABELS = {
    "genre": {
        "salsa": {"label": "Salsa (CMU subjects 60/61)", "description": "Couple dance"},
        "mj_style": {"label": "Michael Jackson style"},
    },
    "source": {"none": {"label": "Any"}, "aist": {"label": "AIST++"}},
}


def frame_model_seeds(out: pathlib.Path) -> int:
    spec = json.loads(dn.default_spec_json())
    spec["conditions"] = TEXT_CONDITIONS
    spec_json = json.dumps(spec)
    tok = dn.Tokenizer(spec_json)
    n = 0
    for name, (dtype, overrides) in FRAME_SEEDS.items():
        cfg = frame_config_for(
            "frame-tiny", tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
        )
        torch.manual_seed(n)
        path = out / f"{name}.safetensors"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_model_file(
            str(path),
            FrameLM(cfg).eval(),
            spec_json,
            {"kind": "fuzz seed", "config": "frame-tiny"},
            dtype=dtype,
            conditioning_labels=FRAME_LABELS,
        )
        n += 1
    raw = (out / "frame_tiny_F16.safetensors").read_bytes()
    (length,) = struct.unpack("<Q", raw[:8])
    write(out / "frame_tiny_header_only.safetensors", raw[: 8 + length])
    return n + 1


# --- text form ------------------------------------------------------------------------------


def text_seeds(out: pathlib.Path, takes: list[pathlib.Path]) -> int:
    spec = json.loads(dn.default_spec_json())
    spec["conditions"] = TEXT_CONDITIONS
    tokenizer = dn.Tokenizer(json.dumps(spec))
    clips = {
        "rest": (dn.Clip(30.0, np.zeros((TEXT_FRAMES, 3)), np.zeros((TEXT_FRAMES, 24, 3))), {})
    }
    for take in takes[:4]:
        dancer = "cmu" + take.stem.split("_")[0]
        conditions = {"source": "cmu"}
        if dancer in TEXT_CONDITIONS["dancer"]:
            conditions["dancer"] = dancer
        clips[take.stem] = (dn.read_bvh(str(take)).resample(30.0).slice(0, TEXT_FRAMES), conditions)
    n = 0
    for name, (clip, conditions) in clips.items():
        ids = np.asarray(tokenizer.encode(clip, conditions))
        whole = tokenizer.to_text(ids).encode()
        frames_only = tokenizer.to_text(ids[tokenizer.prefix_length :]).encode()
        write(out / f"{name}.txt", bytes([TEXT_BINS_BYTE]) + whole)
        write(out / f"{name}.frames.txt", bytes([TEXT_BINS_BYTE]) + frames_only)
        n += 2
    return n


MAPPING_HARNESS = pathlib.Path(__file__).with_name("fuzz_mapping.cpp")


def mapping_words() -> list:
    """fuzz_mapping.cpp's word table (kWords), in its order."""
    text = MAPPING_HARNESS.read_text(encoding="utf-8")
    table = text[text.index("kWords[] = {") : text.index("};", text.index("kWords[] = {"))]
    return [w.encode().decode("unicode_escape") for w in re.findall(r'"([^"]*)"', table)]


def mapping_skeleton_bytes(joints, scale_byte: int = 3) -> bytes:
    """fuzz_mapping's input for (word list, parent index, position in metres) joints: the scale
    byte 3 makes a coordinate unit 1 cm (see the harness's notes)."""
    words = mapping_words()
    out = bytearray([len(joints) - 1, scale_byte])
    unit = 100.0 * 10.0 ** -(scale_byte % 7 - 3)
    for parts, parent, pos in joints:
        out.append(parent + 1)
        out.append(len(parts) - 1)
        out.extend(words.index(w) for w in parts)
        for v in pos:
            out.extend(struct.pack("<h", int(round(max(-32768, min(32767, v * unit))))))
    return bytes(out)


def mapping_seeds(out: pathlib.Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    names = list(dn.smpl_joint_names())
    parents = list(dn.smpl_parents())
    offsets = np.array(dn.smpl_offsets(), dtype=float)
    rest = np.zeros((24, 3))
    for j, p in enumerate(parents):
        rest[j] = offsets[j] + (rest[p] if p >= 0 else 0)
    rest[:, 1] -= rest[:, 1].min() - 0.05
    center = [
        ("Hips", "pelvis"),
        ("Spine", "spine1"),
        ("Chest", "spine3"),
        ("Neck", "neck"),
        ("Head", "head"),
    ]
    limbs = [
        ("Shoulder", "collar", "Chest"),
        ("UpperArm", "shoulder", "Shoulder"),
        ("LowerArm", "elbow", "UpperArm"),
        ("Hand", "wrist", "LowerArm"),
        ("UpperLeg", "hip", "Hips"),
        ("LowerLeg", "knee", "UpperLeg"),
        ("Foot", "ankle", "LowerLeg"),
        ("Toes", "foot", "Foot"),
    ]

    def skeleton(side_words, collars=True, legs=True, twist=False, ik=False):
        joints, index = [], {}

        def add(key, parts, parent_key, pos):
            index[key] = len(joints)
            joints.append((parts, index[parent_key] if parent_key else -1, pos))

        add("root", ["root"], None, [0, 0, 0])
        parent = "root"
        for word, smpl in center:
            add(word, [word], parent, rest[names.index(smpl)])
            parent = word
        for side, sw in zip(("left", "right"), side_words):
            for word, smpl, up in limbs:
                if (word == "Shoulder" and not collars) or (
                    not legs and smpl in ("hip", "knee", "ankle", "foot")
                ):
                    continue
                up_key = up if up in ("Chest", "Hips") else (up, side)
                if word == "UpperArm" and not collars:
                    up_key = "Chest"
                add((word, side), [word, sw], up_key, rest[names.index(f"{side}_{smpl}")])
                if twist and word in ("UpperArm", "UpperLeg"):
                    add(
                        (word + "t", side),
                        [word, "twist", sw],
                        (word, side),
                        rest[names.index(f"{side}_{smpl}")] * 0.98,
                    )
            if ik:
                add(("ik", side), ["ik", "Foot", sw], "root", rest[names.index(f"{side}_ankle")])
        return joints

    seeds = {
        "humanoid": skeleton(("_L", "_R")),
        "left_right": skeleton(("Left", "Right")),
        "no_collars": skeleton((".l", ".r"), collars=False),
        "upper_body": skeleton(("_L", "_R"), legs=False),
        "twist_ik": skeleton(("_L", "_R"), twist=True, ik=True),
    }
    for name, joints in seeds.items():
        (out / f"{name}.bin").write_bytes(mapping_skeleton_bytes(joints))
    (out / "humanoid_mm.bin").write_bytes(mapping_skeleton_bytes(seeds["humanoid"], scale_byte=2))
    return len(seeds) + 1


# --- WAV files ----------------------------------------------------------------------------


def wav_seeds(out: pathlib.Path) -> int:
    tracks = {
        "drums": synth_audio.drums(150.0, 0.02, seconds=0.12, rate=8000),
        "tonal": synth_audio.tonal(120.0, 0.0, seconds=0.25, rate=4000),
    }
    n = 0
    for name, track in tracks.items():
        for encoding in synth_audio.ENCODINGS:
            for channels, extensible in ((1, False), (2, True)):
                data = synth_audio.wav_bytes(
                    track.samples, track.rate, encoding, channels=channels, extensible=extensible
                )
                kind = "ext" if extensible else "plain"
                write(out / f"{name}_{encoding}_{channels}ch_{kind}.wav", data)
                n += 1
    # A LIST chunk before the format and an odd-sized chunk with its pad byte.
    extra = b"LIST" + struct.pack("<I", 13) + b"INFOISFT\x01\x00\x00\x00x" + b"\0"
    write(
        out / "drums_pcm16_list_chunk.wav",
        synth_audio.wav_bytes(tracks["drums"].samples[:500], 8000, extra_chunks=extra),
    )
    return n + 1


def generate_seeds(folder: pathlib.Path) -> int:
    """fuzz_generate reads its input with FuzzedDataProvider, so any bytes are a model and a
    request: a few fixed pseudo-random inputs of several lengths (the committed seeds in
    tests/fuzz/seeds/fuzz_generate/ are more of the same)."""
    import random

    folder.mkdir(parents=True, exist_ok=True)
    rng = random.Random(0)
    for i, n in enumerate((8, 32, 64, 128, 200, 300, 512, 512)):
        (folder / f"random{i}_{n}").write_bytes(bytes(rng.randrange(256) for _ in range(n)))
    return 8


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="folder for <harness>/ seed folders")
    p.add_argument(
        "--shared-data",
        default=os.environ.get("DANCELM_SHARED_DATA", str(REPO_ROOT.parent / "shared" / "data")),
    )
    args = p.parse_args(argv)
    out = pathlib.Path(args.out)
    shared = pathlib.Path(args.shared_data)
    takes = shared_takes(shared) if (shared / "cmu").is_dir() else []
    if not takes:
        print(
            f"make_seeds: no shared data at {shared}: "
            "seeds from fixtures and the bundled model only",
            file=sys.stderr,
        )
    counts = {
        "fuzz_bvh": bvh_seeds(out / "fuzz_bvh", takes),
        "fuzz_mapping": mapping_seeds(out / "fuzz_mapping"),
        "fuzz_model_file": model_seeds(out / "fuzz_model_file")
        + frame_model_seeds(out / "fuzz_model_file"),
        "fuzz_text": text_seeds(out / "fuzz_text", takes),
        "fuzz_wav": wav_seeds(out / "fuzz_wav"),
        "fuzz_generate": generate_seeds(out / "fuzz_generate"),
    }
    print(" ".join(f"{name}: {n} seeds" for name, n in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
