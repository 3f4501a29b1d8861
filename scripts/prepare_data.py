"""Prepares a training corpus: motion files -> Clips -> native token ids on disk.

    prepare_data.py --out CORPUS [--amass DIR]... [--aist DIR]... [--aist-splits DIR]
                    [--aist-manifest TSV]... [--bvh-manifest TSV]... [--bvh-dir DIR]
                    [--val-files 60_13,61_13]
                    [--test-files STEM,...] [--no-trim] [--trim-keep-still 0.5]
                    [--all-phases] [--mirror] [--root-height floor] [--contact-channels]
                    [--fps 30] [--bins 256] [--joints a,b,...]
                    [--max-frames 2000] [--min-seconds 1] [--percentile 0.1] [--strict]

Sources, any mix:
- AMASS folders (`<root>/<SubDataset>/.../*.npz`): split by sub-dataset with the HuMoR
  splits; `shape.npz` files (betas only) are skipped.
- AIST++ motion folders (`*.pkl`): the official splits (crossmodal_train/val/test.txt,
  ignore_list.txt, read from --aist-splits, default the motion folder itself); the val list
  falls back to the test list (AIST++ publishes the same 20 names for both). Dancer, genre
  and music tokens come from the names (as --aist-manifest names them); no tempo, no beats.
- AIST++ takes described by a manifest (../shared/data/aistpp_manifest.tsv: columns `file`,
  `genre` (code, gKR), `genre_name`, `dancer` (d04), `music` (mBR1), `bpm`, `split`, optional
  `frames`): npz files in AMASS's layout or official pkl files, beside the manifest in a
  folder named like its stem (aistpp_manifest.tsv -> aistpp/). Labels, tempo and split
  come from the manifest: genre krump (words "Krump"), dancer aist_d04 ("AIST++ dancer 04
  (Break)"), music mBR1; the beat phase of each take from its motion (kinematic_beats.py).
- BVH sets described by a manifest (tab-separated, header row, columns `file`, `dancer`,
  `genre`, optional `category`, optional `fps` or `fps_override` (empty = the file's own
  frame rate), optional `split`, optional `convention`, optional `music`). Files are found
  beside the manifest in a folder named like its stem before `_manifest` (cmu_manifest.tsv
  -> cmu/), or in --bvh-dir. `--val-files` (`--test-files`) puts files whose name starts
  with one of the given stems into val (test).

Categories: every clip has a `category` (walk, run, jump, climb, sports, martial_arts, misc,
dance, or none when unknown): a manifest's `category` column (a manifest without one holds
dance takes), dance for AIST++, none for AMASS. The genre token of a non-dance take is its
category; dance takes keep their style (salsa, modern, ...). Dancer `unknown` becomes none.

Trimming (on unless --no-trim; the rule is in trimming.py): leading and trailing T-pose,
jump and still frames are cut, keeping --trim-keep-still seconds of stillness next to the
motion. Augmentation of the train split only (val and test takes never are):
--all-phases makes one clip per subsampling phase (120 -> 30 fps: 4, phase p starting at
input frame p), --mirror adds the left-right mirror image of each (native mirror_clip).

Every clip is resampled to the tokenizer's fps; clips shorter than --min-seconds are
dropped and clips longer than --max-frames are cut into parts. The tokenizer's per-channel
ranges are fitted on the train split only (native fit_spec); every token is made by the
native tokenizer.

The corpus folder (docs/FORMAT.md, "Corpus"):
    tokens.u16      every clip's sequence (BOS, conditions, frames with separators), uint16,
                    back to back: numpy.memmap(path, dtype='<u2', mode='r')
    beats.f32       every clip's frames' (bpm, phase), float32, (0, 0) for no beat
    conditioning_labels.json  the values' words and genres (train.py --conditioning-labels)
    index.json      format, version, tokenizer facts, clips [{name, take, source_file,
                    source, split, category, conditions, augmentation, trim, frames, part,
                    offset, length, start_s, beat_offset, beat, quantization}], skipped
                    [{file, reason}], sources, frames_by_category, frames_by_condition,
                    beats, created
    tokenizer.json  the fitted tokenizer spec

The work is done by dancelm_tools.prepare (prepare_corpus) and dancelm_tools.corpus (the
folder's files, Corpus to read it back).
"""

from __future__ import annotations

import argparse
import sys

from dancelm_tools.output_paths import check_run_folder
from dancelm_tools.trimming import KEEP_STILL


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[1:]),
    )
    p.add_argument("--out", required=True, help="corpus folder to write")
    p.add_argument("--amass", action="append", default=[], help="AMASS root folder")
    p.add_argument("--aist", action="append", default=[], help="AIST++ motions folder")
    p.add_argument("--aist-splits", help="folder with crossmodal_*.txt and ignore_list.txt")
    p.add_argument("--aist-manifest", action="append", default=[], help="AIST++ manifest (.tsv)")
    p.add_argument("--bvh-manifest", action="append", default=[], help="BVH manifest (.tsv)")
    p.add_argument("--bvh-dir", help="folder of the manifest's BVH files")
    p.add_argument("--val-files", default="", help="comma-separated file stems for val")
    p.add_argument("--test-files", default="", help="comma-separated file stems for test")
    p.add_argument(
        "--no-trim",
        action="store_true",
        help="keep every frame (default: cut T-pose, jump and still ends)",
    )
    p.add_argument(
        "--trim-keep-still",
        type=float,
        default=KEEP_STILL,
        help="seconds of stillness kept next to the motion when trimming",
    )
    p.add_argument(
        "--all-phases",
        action="store_true",
        help="train: one clip per subsampling phase (120 -> 30 fps: 4)",
    )
    p.add_argument(
        "--mirror", action="store_true", help="train: add the left-right mirror image of every clip"
    )
    p.add_argument(
        "--root-height",
        choices=["absolute", "floor"],
        default="absolute",
        help="the root-height channel: above the world origin (spec v1) or above the clip's "
        "floor, the one floor rule (spec v2, docs/FORMAT.md)",
    )
    p.add_argument(
        "--contact-channels",
        action="store_true",
        help="two foot-contact channels first in each frame, the contact rule's 0/1 labels "
        "(spec v2, docs/FORMAT.md)",
    )
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--bins", type=int, default=256)
    p.add_argument("--joints", help="comma-separated SMPL joints (default: the paper's 13)")
    p.add_argument("--max-frames", type=int, default=2000)
    p.add_argument("--min-seconds", type=float, default=1.0)
    p.add_argument("--percentile", type=float, default=0.1)
    p.add_argument("--strict", action="store_true", help="stop at the first unreadable file")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    try:
        check_run_folder(args.out, "corpus folder")  # before importing the readers
        from dancelm_tools.prepare import prepare_corpus

        prepare_corpus(
            args.out,
            amass=args.amass,
            aist=args.aist,
            aist_splits=args.aist_splits,
            aist_manifests=args.aist_manifest,
            manifests=args.bvh_manifest,
            bvh_dir=args.bvh_dir,
            val_files=[s for s in args.val_files.split(",") if s],
            test_files=[s for s in args.test_files.split(",") if s],
            trim=not args.no_trim,
            keep_still=args.trim_keep_still,
            all_phases=args.all_phases,
            mirror=args.mirror,
            root_height=args.root_height,
            contact_channels=args.contact_channels,
            fps=args.fps,
            bins=args.bins,
            joints=[j for j in (args.joints or "").split(",") if j] or None,
            max_frames=args.max_frames,
            min_seconds=args.min_seconds,
            percentile=args.percentile,
            strict=args.strict,
            progress=not args.no_progress,
            log=lambda s: print(s, file=sys.stderr),
        )
    except ValueError as e:  # DataError, MotionFileError, and the native module's (bad spec, clip)
        print(f"prepare_data: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
