"""Data preparation: motion files -> Clips -> native token ids in a corpus folder
(dancelm_tools.corpus). The command is scripts/prepare_data.py, whose help describes the
sources, splits, categories, trimming and augmentation; docs/TRAINING.md has the details.

Names to import: prepare_corpus, HUMOR_SPLITS, read_manifest, aist_manifest_items,
aist_conditions (Corpus, load_corpus and DataError are in dancelm_tools.corpus).
"""

from __future__ import annotations

import collections
import csv
import datetime
import json
import os
import re
from dataclasses import dataclass, field

import numpy as np

import dancelm_native
from dancelm_tools import condition_labels, kinematic_beats
from dancelm_tools.corpus import (
    BEATS_FILE,
    CORPUS_FORMAT,
    CORPUS_VERSION,
    INDEX_FILE,
    LABELS_FILE,
    SPEC_FILE,
    SPLITS,
    TOKENS_FILE,
    DataError,
    write_corpus_files,
)
from dancelm_tools.motion_readers import (
    MotionFileError,
    parse_aist_name,
    read_aist_pickle,
    read_amass_npz,
)
from dancelm_tools.trimming import KEEP_STILL, trim_range

# What a manifest's `category` column may say (docs/TRAINING.md, "Categories"); `none`: unknown.
CATEGORIES = ("walk", "run", "jump", "climb", "sports", "martial_arts", "misc", "dance", "none")
# CMU take ids: subject_trial at the start of a file's stem (05_20_cgspeed-mb -> 05_20).
CMU_TAKE = re.compile(r"^(\d+_\d+)(?:_|$)")

# HuMoR's splits of AMASS by sub-dataset (docs/TRAINING.md, section 1, `--amass`).
HUMOR_SPLITS = {
    "train": [
        "CMU",
        "MPI_Limits",
        "TotalCapture",
        "Eyes_Japan_Dataset",
        "KIT",
        "BioMotionLab_NTroje",
        "BMLmovi",
        "EKUT",
        "ACCAD",
    ],
    "val": ["MPI_HDM05", "SFU", "MPI_mosh"],
    "test": ["Transitions_mocap", "HumanEva"],
}


@dataclass
class Item:
    """One motion file on its way into the corpus."""

    path: str
    kind: str  # "amass", "aist", "bvh"
    split: str
    conditions: dict
    fps: float | None = None  # BVH frame-rate override
    convention: str | None = None  # BVH skeleton convention override
    category: str = "none"  # walk, run, ..., dance; none: unknown
    bpm: float | None = None  # the song's tempo (AIST++ manifest), None: no music
    frames: int | None = None  # the frame count its manifest states, checked when read
    words: dict = field(default_factory=dict)  # group -> value -> {label, description}

    @property
    def take(self) -> str:
        """The source file's stem: every clip made from the file says which take it is."""
        return os.path.splitext(os.path.basename(self.path))[0]


@dataclass
class Prepared:
    item: Item
    clip: object  # dancelm_native.Clip at the tokenizer's fps
    part: int = 0
    name: str = ""
    augmentation: dict = field(default_factory=lambda: {"phase": 0, "mirrored": False})
    trim: dict | None = None  # Trim.as_index() of the take, None when not trimmed
    start_s: float = 0.0  # the time of the clip's first frame in its take
    beats: kinematic_beats.TakeBeats | None = None  # the take's beat grid, None: no music


@dataclass
class Skips:
    entries: list = field(default_factory=list)

    def add(self, path: str, reason: str) -> None:
        self.entries.append({"file": path, "reason": reason})

    def summary(self) -> str:
        if not self.entries:
            return "skipped nothing"
        counts = collections.Counter(e["reason"].split(":")[0] for e in self.entries)
        lines = [f"skipped {len(self.entries)} file(s):"]
        lines += [f"  {n:5d}  {reason}" for reason, n in counts.most_common()]
        return "\n".join(lines)


# ----------------------------------------------------------------------------- sources


def humor_split_of(path: str, root: str) -> str | None:
    """The HuMoR split of an AMASS file, from the sub-dataset folder in its path."""
    parts = os.path.relpath(path, root).split(os.sep)
    names = {name.lower(): split for split, names in HUMOR_SPLITS.items() for name in names}
    for part in [os.path.basename(os.path.normpath(root))] + parts[:-1]:
        if part.lower() in names:
            return names[part.lower()]
    return None


def amass_items(root: str, skips: Skips) -> list[Item]:
    if not os.path.isdir(root):
        raise DataError(f"{root}: AMASS folder not found")
    items = []
    for dirpath, _, files in sorted(os.walk(root)):
        for name in sorted(files):
            if not name.endswith(".npz"):
                continue
            path = os.path.join(dirpath, name)
            if name == "shape.npz":
                skips.add(path, "AMASS shape file: body shape only, no motion")
                continue
            split = humor_split_of(path, root)
            if split is None:
                skips.add(path, "AMASS sub-dataset not in the HuMoR splits")
                continue
            items.append(Item(path, "amass", split, {"source": "amass"}))
    return items


def read_name_list(path: str) -> list[str]:
    with open(path, encoding="utf-8") as f:
        return [line.strip() for line in f if line.strip()]


def aist_split_lists(split_dir: str) -> tuple[dict, set]:
    """name -> split, and the ignore list, from AIST++'s split files in `split_dir`."""

    def path(name):
        return os.path.join(split_dir, name)

    if not os.path.exists(path("crossmodal_train.txt")):
        raise DataError(
            f"{path('crossmodal_train.txt')}: AIST++ split file not found "
            f"(pass --aist-splits with the folder holding crossmodal_*.txt)"
        )
    split_of = {name: "train" for name in read_name_list(path("crossmodal_train.txt"))}
    val_file = path("crossmodal_val.txt")
    if not os.path.exists(val_file):
        val_file = path("crossmodal_test.txt")
    if os.path.exists(val_file):
        for name in read_name_list(val_file):
            split_of[name] = "val"
    ignore = (
        set(read_name_list(path("ignore_list.txt")))
        if os.path.exists(path("ignore_list.txt"))
        else set()
    )
    return split_of, ignore


def aist_items(root: str, split_dir: str | None, skips: Skips) -> list[Item]:
    if not os.path.isdir(root):
        raise DataError(f"{root}: AIST++ folder not found")
    split_of, ignore = aist_split_lists(split_dir or root)
    items = []
    for name in sorted(os.listdir(root)):
        if not name.endswith(".pkl"):
            continue
        path = os.path.join(root, name)
        stem = name[:-4]
        if stem in ignore:
            skips.add(path, "AIST++ ignore list")
            continue
        codes = parse_aist_name(stem)
        if codes is None:
            skips.add(path, "name does not follow the AIST++ pattern g<genre>_s.._c.._d.._m.._ch..")
            continue
        split = split_of.get(stem)
        if split is None:
            skips.add(path, "AIST++ name not in the official splits")
            continue
        try:
            conditions, words = aist_conditions(
                "g" + codes["genre"], codes["dancer"], codes["music"]
            )
        except DataError as e:
            skips.add(path, str(e))
            continue
        items.append(
            Item(
                path, "aist", split, {**conditions, "source": "aist"}, category="dance", words=words
            )
        )
    return items


def aist_conditions(genre_code: str, dancer: str, music: str, genre_name: str = "", bpm=None):
    """(conditions, words) of an AIST++ take: the genre id of its code (the native alias table,
    gKR -> krump), dancer aist_d04, music the song id (mBR1, as AIST++ writes it); the words
    say the same for an animator ("Krump", "AIST++ dancer 04 (Break)")."""
    aliases = dancelm_native.CONDITION_ALIASES
    genre = aliases["genre"].get(genre_code)
    if genre is None:
        raise DataError(
            f"AIST++ genre code '{genre_code}' is not one of {sorted(aliases['genre'])}"
        )
    dancer_id = aliases["dancer"].get(dancer)
    if dancer_id is None:
        raise DataError(f"AIST++ dancer '{dancer}' is not one of d01 ... d30")
    if not re.fullmatch(r"m[A-Z]{2}\d", music):
        raise DataError(f"AIST++ music '{music}' is not a song id like mBR1")
    name = genre_name or genre.replace("_", " ").title()
    tempo = f", {bpm:g} BPM" if bpm else ""
    words = {
        "genre": {genre: {"label": name, "description": f"AIST++ {name} ({genre_code})"}},
        "dancer": {
            dancer_id: {
                "label": f"AIST++ dancer {dancer[1:]} ({name})",
                "description": f"AIST Dance Video Database dancer {dancer}, who dances {name}",
            }
        },
        "music": {
            music: {
                "label": f"AIST++ song {music} ({name}{tempo})",
                "description": f"AIST Dance Video Database song {music}{tempo}",
            }
        },
    }
    return {"dancer": dancer_id, "genre": genre, "music": music}, words


# The columns an AIST++ manifest must have (../shared/data/aistpp_manifest.tsv).
AIST_MANIFEST_COLUMNS = ("file", "genre", "genre_name", "dancer", "music", "bpm", "split")


def aist_manifest_items(
    manifest: str, val_files: list[str] = (), test_files: list[str] = ()
) -> list[Item]:
    """The takes an AIST++ manifest lists (its files beside it in the folder named like its
    stem: aistpp_manifest.tsv -> aistpp/): labels, tempo and split from the manifest's
    columns (the file name is not parsed again); npz (AMASS layout) or official pkl files."""
    try:
        with open(manifest, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except OSError as e:
        raise DataError(f"{manifest}: cannot read the manifest: {e.strerror or e}") from None
    if not rows:
        raise DataError(f"{manifest}: the manifest has no rows")
    missing = [c for c in AIST_MANIFEST_COLUMNS if c not in rows[0]]
    if missing:
        raise DataError(
            f"{manifest}: the AIST++ manifest lacks column(s) {missing} (found {sorted(rows[0])})"
        )
    folder = bvh_folder_for(manifest)
    source = os.path.basename(folder.rstrip(os.sep)) or "aist"
    items = []
    for i, row in enumerate(rows, start=2):
        where = f"{manifest}, line {i}"
        name = (row["file"] or "").strip()
        if not name:
            raise DataError(f"{where}: empty 'file'")
        path = os.path.join(folder, name)
        if not os.path.isfile(path):
            raise DataError(f"{where}: names '{name}', which is not a file ({path} not found)")
        if not name.endswith((".npz", ".pkl")):
            raise DataError(f"{where}: '{name}' is neither an .npz nor an AIST++ .pkl file")
        try:
            bpm = float(row["bpm"])
        except (TypeError, ValueError):
            raise DataError(f"{where}: bpm '{row['bpm']}' is not a number") from None
        if not 20 <= bpm <= 400:
            raise DataError(f"{where}: bpm {bpm:g} is not a tempo (20 to 400)")
        split = (row["split"] or "").strip()
        split = held_out_split(name, list(val_files), list(test_files)) or split
        if split not in SPLITS:
            raise DataError(f"{where}: split '{split}', expected one of {SPLITS}")
        frames = (row.get("frames") or "").strip()
        try:
            conditions, words = aist_conditions(
                row["genre"].strip(),
                row["dancer"].strip(),
                row["music"].strip(),
                row["genre_name"].strip(),
                bpm,
            )
        except DataError as e:
            raise DataError(f"{where}: {e}") from None
        items.append(
            Item(
                path,
                "aist",
                split,
                {**conditions, "source": source},
                category="dance",
                bpm=bpm,
                frames=int(frames) if frames.isdigit() else None,
                words=words,
            )
        )
    return items


def read_manifest(path: str) -> list[dict]:
    """Rows of a BVH manifest (tab-separated, header with at least file, dancer, genre)."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except OSError as e:
        raise DataError(f"{path}: cannot read the manifest: {e.strerror or e}") from None
    if not rows:
        raise DataError(f"{path}: the manifest has no rows")
    missing = {"file", "dancer", "genre"} - set(rows[0])
    if missing:
        raise DataError(
            f"{path}: the manifest lacks column(s) {sorted(missing)} (found {sorted(rows[0])})"
        )
    for i, row in enumerate(rows, start=2):
        if not (row.get("file") or "").strip():
            raise DataError(f"{path}, line {i}: empty 'file'")
    return rows


def bvh_folder_for(manifest: str) -> str:
    stem = os.path.splitext(os.path.basename(manifest))[0]
    if stem.endswith("_manifest"):
        stem = stem[: -len("_manifest")]
    return os.path.join(os.path.dirname(os.path.abspath(manifest)), stem)


def held_out_split(name: str, val_files: list[str], test_files: list[str]) -> str | None:
    """val or test when the file name starts with one of the given stems, else None."""
    val = any(name.startswith(stem) for stem in val_files)
    test = any(name.startswith(stem) for stem in test_files)
    if val and test:
        raise DataError(f"{name}: matches both --val-files and --test-files")
    return "val" if val else "test" if test else None


def bvh_items(
    manifest: str, bvh_dir: str | None, val_files: list[str], test_files: list[str] = ()
) -> list[Item]:
    rows = read_manifest(manifest)
    folder = bvh_dir or bvh_folder_for(manifest)
    source = os.path.basename(folder.rstrip(os.sep)) or "bvh"
    has_category = "category" in rows[0]
    items = []
    for i, row in enumerate(rows, start=2):
        name = row["file"].strip()
        path = os.path.join(folder, name)
        if not os.path.isfile(path):
            raise DataError(
                f"{manifest}, line {i}: names '{name}', which is not a file ({path} not found)"
            )
        fps_text = (row.get("fps_override") or row.get("fps") or "").strip()
        fps = None
        if fps_text:
            try:
                fps = float(fps_text)
            except ValueError:
                raise DataError(f"{manifest}, line {i}: fps '{fps_text}' is not a number") from None
            if not fps > 0:
                raise DataError(f"{manifest}, line {i}: fps must be positive, got {fps_text}")
        split = (row.get("split") or "").strip() or "train"
        split = held_out_split(name, val_files, list(test_files)) or split
        if split not in SPLITS:
            raise DataError(f"{manifest}, line {i}: split '{split}', expected one of {SPLITS}")
        # A manifest without a category column lists dance takes (cmu_manifest.tsv).
        category = (row.get("category") or "").strip() or ("none" if has_category else "dance")
        if category not in CATEGORIES:
            raise DataError(
                f"{manifest}, line {i}: category '{category}', expected one of {CATEGORIES}"
            )
        style = row["genre"].strip() or "none"
        dancer = row["dancer"].strip()
        conditions = {
            "dancer": "none" if dancer in ("", "unknown") else dancer,
            # a non-dance take's genre is its category; dance keeps its style
            "genre": style if category in ("dance", "none") else category,
            "music": (row.get("music") or "").strip() or "none",
            "source": source,
        }
        convention = (row.get("convention") or "").strip() or None
        items.append(
            Item(path, "bvh", split, conditions, fps=fps, convention=convention, category=category)
        )
    return items


def take_key(item: Item) -> str | None:
    """What makes two files the same take: CMU's subject_trial (05_20 comes on two skeletons:
    05_20_cgspeed-mb and 05_20_cgspeed-daz), AIST++'s sequence name (one take as the manifest's
    npz and as the official pkl)."""
    if item.kind == "bvh":
        m = CMU_TAKE.match(item.take)
        return f"CMU take {m.group(1)}" if m else None
    if item.kind == "aist":
        return f"AIST++ take {item.take}"
    return None


def check_held_out_takes(items: list[Item]) -> None:
    """A take held out in val or test must not be in train under another file or source."""
    held_out = {}
    for item in items:
        key = take_key(item)
        if key and item.split != "train":
            held_out.setdefault(key, item)
    for item in items:
        key = take_key(item)
        if key and item.split == "train" and key in held_out:
            other = held_out[key]
            raise DataError(
                f"{item.path}: {key} is in train, but "
                f"{os.path.basename(other.path)} (the same take) is in "
                f"{other.split}: hold out every file of a take"
            )


# ----------------------------------------------------------------------------- reading


def read_item(item: Item):
    """The item's Clip at its own frame rate; errors name the file."""
    if item.kind == "amass":
        return read_amass_npz(item.path)
    if item.kind == "aist":
        if item.path.endswith(".npz"):  # the manifest's AMASS layout
            return read_amass_npz(item.path)
        return read_aist_pickle(item.path)
    if item.kind == "bvh":
        if not hasattr(dancelm_native, "read_bvh"):
            raise DataError("this build of dancelm_native has no read_bvh: rebuild the module")
        kwargs = {}
        if item.fps is not None:
            kwargs["fps"] = item.fps
        if item.convention is not None:
            kwargs["convention"] = item.convention
        try:
            return dancelm_native.read_bvh(item.path, **kwargs)
        except ValueError as e:
            message = str(e)
            raise DataError(
                message if item.path in message else f"{item.path}: {message}"
            ) from None
    raise AssertionError(item.kind)


def cut(clip, max_frames: int) -> list:
    """[(first frame, part)]: parts of at most max_frames, of about equal length (no tiny
    tail)."""
    if clip.frames <= max_frames:
        return [(0, clip)]
    n = -(-clip.frames // max_frames)
    bounds = np.linspace(0, clip.frames, n + 1).round().astype(int)
    return [(int(a), clip.slice(int(a), int(b))) for a, b in zip(bounds[:-1], bounds[1:])]


def subsampling_phases(source_fps: float, fps: float) -> int:
    """How many different frame sets subsampling gives: round(source / target), at least 1
    (120 -> 30 fps: 4; 60 -> 30: 2; 30 -> 30: 1)."""
    return max(1, round(source_fps / fps))


def augmented_versions(clip, fps: float, all_phases: bool, mirror: bool) -> list:
    """[(augmentation, clip at fps)] of a take at its own frame rate: phase p starts at input
    frame p (time p / source fps); with mirror, each phase also mirrored."""
    phases = subsampling_phases(clip.fps, fps) if all_phases else 1
    out = []
    for phase in range(phases):
        if abs(clip.fps - fps) > 1e-9 or phase:
            at_fps = clip.resample(fps, start=phase / clip.fps)
        else:
            at_fps = clip
        out.append(({"phase": phase, "mirrored": False}, at_fps))
        if mirror:
            out.append(({"phase": phase, "mirrored": True}, dancelm_native.mirror_clip(at_fps)))
    return out


def augmented_name(take: str, augmentation: dict) -> str:
    """The take's stem, then ~p<phase> for phases other than 0 and ~m when mirrored."""
    return (
        take
        + (f"~p{augmentation['phase']}" if augmentation["phase"] else "")
        + ("~m" if augmentation["mirrored"] else "")
    )


def load_items(
    items: list[Item],
    fps: float,
    min_seconds: float,
    max_frames: int,
    skips: Skips,
    strict: bool,
    progress: bool,
    trim: bool = True,
    keep_still: float = KEEP_STILL,
    all_phases: bool = False,
    mirror: bool = False,
) -> list[Prepared]:
    from tqdm import tqdm

    out = []
    for item in tqdm(items, desc="reading motion", unit="file", disable=not progress):
        try:
            clip = read_item(item)
        except (MotionFileError, DataError) as e:
            if strict:
                raise DataError(str(e)) from None
            skips.add(item.path, f"unreadable: {e}")
            continue
        if item.frames is not None and clip.frames != item.frames:
            message = f"{item.path}: {clip.frames} frames, its manifest says {item.frames}"
            if strict:
                raise DataError(message)
            skips.add(item.path, f"unreadable: {message}")
            continue
        # The beat grid from the whole take, before trimming: every clip of it shares it.
        beats = None
        if item.bpm is not None:
            beats = kinematic_beats.take_beats(clip.joint_positions(), clip.fps, item.bpm)
        trimmed, take_start_s = None, 0.0
        if trim:
            t = trim_range(clip, keep_still)
            trimmed = t.as_index()
            if t.motionless:
                skips.add(
                    item.path, "motionless: no frame moves after trimming its T-pose and still ends"
                )
                continue
            clip = clip.slice(t.start, t.stop)
            take_start_s = t.start / t.fps
        if clip.frames / clip.fps < min_seconds:
            skips.add(
                item.path,
                f"shorter than {min_seconds:g} s"
                f"{' after trimming' if trim else ''}: "
                f"{clip.frames / clip.fps:.2f} s",
            )
            continue
        # Val and test takes are never augmented: they are scored as they are.
        train = item.split == "train"
        for augmentation, version in augmented_versions(
            clip, fps, all_phases and train, mirror and train
        ):
            pieces = cut(version, max_frames)
            base = augmented_name(item.take, augmentation)
            phase_s = augmentation["phase"] / clip.fps
            for part, (first, piece) in enumerate(pieces):
                out.append(
                    Prepared(
                        item,
                        piece,
                        part,
                        name=base if len(pieces) == 1 else f"{base}#{part}",
                        augmentation=augmentation,
                        trim=trimmed,
                        start_s=take_start_s + phase_s + first / version.fps,
                        beats=beats,
                    )
                )
    return out


# ----------------------------------------------------------------------------- writing


def base_spec(
    fps: float,
    bins: int,
    joints: list[str] | None,
    prepared: list[Prepared],
    root_height: str = "absolute",
    contact_channels: bool = False,
) -> str:
    """The default spec with the given fps, bins, joints, root height ("absolute" or "floor")
    and contact channels, and every conditioning value that the prepared clips name (each
    group starting with "none"); ranges not yet fitted (docs/FORMAT.md, tokenizer spec v2)."""
    spec = json.loads(dancelm_native.default_spec_json(root_height, contact_channels))
    spec["fps"] = fps
    spec["bins"] = bins
    if joints:
        order = dancelm_native.smpl_joint_names()
        unknown = [j for j in joints if j not in order]
        if unknown:
            raise DataError(f"--joints: unknown SMPL joint(s) {unknown}; known: {order}")
        spec["joints"] = sorted(set(joints), key=order.index)
        default = {c["name"]: c for c in spec["channels"]}
        spec["channels"] = [
            default.get(n, {"name": n, "lo": -np.pi, "hi": np.pi})
            for n in dancelm_native.channel_names(
                spec["joints"], spec.get("root_channels", True), contact_channels
            )
        ]
    values = {group: set() for group in spec["conditions"]}
    for p in prepared:
        for group, value in p.item.conditions.items():
            if group not in values:
                raise DataError(f"{p.item.path}: unknown conditioning group '{group}'")
            values[group].add(value)
    spec["conditions"] = {g: ["none"] + sorted(v - {"none"}) for g, v in values.items()}
    return json.dumps(spec)


@dataclass
class Sources:
    """Where the motion comes from (prepare_data.py's source flags) and which files are
    held out by name."""

    amass: list[str] = field(default_factory=list)
    aist: list[str] = field(default_factory=list)
    aist_splits: str | None = None
    aist_manifests: list[str] = field(default_factory=list)
    manifests: list[str] = field(default_factory=list)  # BVH manifests
    bvh_dir: str | None = None
    val_files: list[str] = field(default_factory=list)
    test_files: list[str] = field(default_factory=list)

    def items(self, skips: Skips) -> list[Item]:
        """Every motion file of every source, with its split; held-out takes checked."""
        items: list[Item] = []
        for root in self.amass:
            items += amass_items(root, skips)
        for root in self.aist:
            items += aist_items(root, self.aist_splits, skips)
        for manifest in self.aist_manifests:
            items += aist_manifest_items(manifest, self.val_files, self.test_files)
        for manifest in self.manifests:
            items += bvh_items(manifest, self.bvh_dir, self.val_files, self.test_files)
        if not items:
            raise DataError("no motion files found in the given sources")
        check_held_out_takes(items)
        return items

    def as_index(self) -> dict:
        return {
            "amass": [os.path.abspath(p) for p in self.amass],
            "aist": [os.path.abspath(p) for p in self.aist],
            "aist_manifests": [os.path.abspath(p) for p in self.aist_manifests],
            "bvh_manifests": [os.path.abspath(p) for p in self.manifests],
            "val_files": list(self.val_files),
            "test_files": list(self.test_files),
        }


def fit_tokenizer(
    prepared: list[Prepared],
    fps: float,
    bins: int,
    joints: list[str] | None,
    root_height: str,
    contact_channels: bool,
    percentile: float,
) -> tuple:
    """(spec JSON, Tokenizer, train clips): the spec's ranges fitted on the train split only
    (native fit_spec)."""
    train = [p.clip for p in prepared if p.item.split == "train"]
    if not train:
        raise DataError("no clip in the train split: the tokenizer ranges are fitted on it")
    spec_json = dancelm_native.fit_spec(
        base_spec(fps, bins, joints, prepared, root_height, contact_channels), train, percentile
    )
    tokenizer = dancelm_native.Tokenizer(spec_json)
    if tokenizer.vocab_size > 65536:
        raise DataError(f"vocabulary of {tokenizer.vocab_size} does not fit uint16 tokens")
    return spec_json, tokenizer, train


def quantization_entry(q: dict) -> dict:
    """A clip's quantization error under the fitted ranges (degrees), as the index keeps it."""
    return {
        "mean_abs_error_deg": q["mean_abs_error_deg"],
        "max_abs_error_deg": q["max_abs_error_deg"],
        "max_abs_in_range_error_deg": q["max_abs_in_range_error_deg"],
        "clamped_fraction": q["clamped_fraction"],
        "per_joint_mean_abs_error_deg": {
            j: e["mean_abs_error_deg"] for j, e in q["per_joint"].items()
        },
        "per_joint_max_abs_error_deg": {
            j: e["max_abs_error_deg"] for j, e in q["per_joint"].items()
        },
    }


def encode_clips(prepared: list[Prepared], tokenizer) -> tuple:
    """(clip entries of the index, every clip's tokens back to back (uint16), every clip's
    frames' beats (bpm, phase; float32)): each clip by the native tokenizer."""
    clips, chunks, beat_rows, offset, beat_offset = [], [], [], 0, 0
    for p in prepared:
        ids = tokenizer.encode(p.clip, p.item.conditions)
        chunks.append(ids.astype(np.uint16))
        frames = int((len(ids) - tokenizer.prefix_length) // tokenizer.tokens_per_frame)
        beat_rows.append(kinematic_beats.frame_beats(p.beats, p.start_s, frames, p.clip.fps))
        clips.append(
            {
                "name": p.name,
                "take": p.item.take,
                "source_file": os.path.abspath(p.item.path),
                "source": p.item.conditions.get("source", "none"),
                "split": p.item.split,
                "category": p.item.category,
                "conditions": {g: p.item.conditions.get(g, "none") for g in tokenizer.conditions},
                "augmentation": p.augmentation,
                "trim": p.trim,
                "frames": frames,
                "part": p.part,
                "offset": offset,
                "length": int(len(ids)),
                "start_s": round(p.start_s, 6),
                "beat_offset": beat_offset,
                "beat": p.beats.as_index() if p.beats is not None else {"source": "none"},
                "quantization": quantization_entry(tokenizer.quantization_report(p.clip)),
            }
        )
        offset += len(ids)
        beat_offset += frames
    tokens = np.concatenate(chunks) if chunks else np.zeros(0, np.uint16)
    beats = np.concatenate(beat_rows) if beat_rows else np.zeros((0, 2), np.float32)
    return clips, tokens, beats


def corpus_index(
    clips: list[dict],
    prepared: list[Prepared],
    tokenizer,
    tokens: np.ndarray,
    sources: Sources,
    skips: Skips,
    *,
    fps: float,
    trim: bool,
    keep_still: float,
    all_phases: bool,
    mirror: bool,
    percentile: float,
    train_clips: int,
) -> dict:
    """The corpus's index.json (docs/FORMAT.md, "Corpus"): the tokenizer's facts, the clips,
    the frames by split, category and condition, the beats, what was skipped and how the
    corpus was made."""
    by_condition = frames_by_condition(clips)
    beat_summary = beats_summary(prepared)
    split_frames = {s: sum(c["frames"] for c in clips if c["split"] == s) for s in SPLITS}
    by_category = frames_by_category(clips)
    return {
        "format": CORPUS_FORMAT,
        "version": CORPUS_VERSION,
        "tokens_file": TOKENS_FILE,
        "dtype": "uint16",
        "tokenizer_file": SPEC_FILE,
        "fps": fps,
        "vocab_size": tokenizer.vocab_size,
        "tokens_per_frame": tokenizer.tokens_per_frame,
        "prefix_length": tokenizer.prefix_length,
        "total_tokens": int(tokens.size),
        "frames": split_frames,
        # split -> category -> {"frames": all clips, "original_frames": phase 0, unmirrored}
        "frames_by_category": by_category,
        # group (genre, dancer, source) -> split -> value -> {"frames", "original_frames"}
        "frames_by_condition": by_condition,
        "beats_file": BEATS_FILE,
        "beats": beat_summary,
        "labels_file": LABELS_FILE,
        "clips": clips,
        "skipped": skips.entries,
        "sources": sources.as_index(),
        "trim": {
            "enabled": bool(trim),
            "keep_still_s": keep_still,
            "rule": "scripts/dancelm_tools/trimming.py",
        },
        "augmentation": {
            "all_phases": bool(all_phases),
            "mirror": bool(mirror),
            "splits": ["train"],
        },
        "fit": {"split": "train", "percentile": percentile, "clips": train_clips},
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def prepare_corpus(
    out_dir: str,
    *,
    amass=(),
    aist=(),
    aist_splits=None,
    aist_manifests=(),
    manifests=(),
    bvh_dir=None,
    val_files=(),
    test_files=(),
    fps=30.0,
    bins=256,
    joints=None,
    max_frames=2000,
    min_seconds=1.0,
    percentile=0.1,
    strict=False,
    trim=True,
    keep_still=KEEP_STILL,
    all_phases=False,
    mirror=False,
    root_height="absolute",
    contact_channels=False,
    progress=True,
    log=print,
) -> dict:
    """Builds the corpus folder; returns its index (as written to index.json). The steps:
    find the sources' items, read, trim, augment and cut them (load_items), fit the
    tokenizer on the train split, encode every clip, write the folder's files."""
    if not keep_still >= 0:
        raise DataError(f"--trim-keep-still must be 0 or more seconds, got {keep_still}")
    sources = Sources(
        amass=list(amass),
        aist=list(aist),
        aist_splits=aist_splits,
        aist_manifests=list(aist_manifests),
        manifests=list(manifests),
        bvh_dir=bvh_dir,
        val_files=list(val_files),
        test_files=list(test_files),
    )
    skips = Skips()
    items = sources.items(skips)
    prepared = load_items(
        items,
        fps,
        min_seconds,
        max_frames,
        skips,
        strict,
        progress,
        trim=trim,
        keep_still=keep_still,
        all_phases=all_phases,
        mirror=mirror,
    )
    spec_json, tokenizer, train = fit_tokenizer(
        prepared, fps, bins, joints, root_height, contact_channels, percentile
    )
    os.makedirs(out_dir, exist_ok=True)
    clips, tokens, beats = encode_clips(prepared, tokenizer)

    labels = condition_labels.corpus_labels(
        conditioning_of_spec(spec_json), [p.item for p in prepared if p.item.split == "train"]
    )
    index = corpus_index(
        clips,
        prepared,
        tokenizer,
        tokens,
        sources,
        skips,
        fps=fps,
        trim=trim,
        keep_still=keep_still,
        all_phases=all_phases,
        mirror=mirror,
        percentile=percentile,
        train_clips=len(train),
    )
    write_corpus_files(
        out_dir,
        {
            TOKENS_FILE: lambda f: f.write(tokens.astype("<u2").tobytes()),
            BEATS_FILE: lambda f: f.write(beats.astype("<f4").tobytes()),
            LABELS_FILE: lambda f: f.write(json.dumps(labels, indent=1).encode()),
            SPEC_FILE: lambda f: f.write(spec_json.encode()),
            INDEX_FILE: lambda f: f.write(json.dumps(index, indent=1).encode()),
        },
    )
    log(
        f"corpus {out_dir}: {len(clips)} clips, {tokens.size:,} tokens; frames "
        + ", ".join(f"{s} {n:,}" for s, n in index["frames"].items())
    )
    log(category_table(index["frames_by_category"], fps))
    log(condition_table(index["frames_by_condition"], fps))
    log(beats_table(index["beats"]))
    log(skips.summary())
    return index


def conditioning_of_spec(spec_json: str) -> dict:
    return {g: list(v) for g, v in json.loads(spec_json)["conditions"].items()}


# The groups whose minutes the corpus records (music follows the genre: six songs a genre).
MINUTES_GROUPS = ("genre", "dancer", "source")


def frames_by_condition(clips: list[dict]) -> dict:
    """group -> split -> value -> {"frames", "original_frames"} (as frames_by_category)."""
    out = {}
    for group in MINUTES_GROUPS:
        for c in clips:
            entry = (
                out.setdefault(group, {})
                .setdefault(c["split"], {})
                .setdefault(c["conditions"].get(group, "none"), {"frames": 0, "original_frames": 0})
            )
            entry["frames"] += c["frames"]
            if c["augmentation"]["phase"] == 0 and not c["augmentation"]["mirrored"]:
                entry["original_frames"] += c["frames"]
    return {g: {s: dict(sorted(v.items())) for s, v in splits.items()} for g, splits in out.items()}


def condition_table(by_condition: dict, fps: float) -> str:
    """Minutes per genre, dancer and source in each split (original / with augmentation)."""
    lines = []
    for group, splits in by_condition.items():
        lines.append(f"minutes by {group} (original / with augmentation):")
        for split, values in splits.items():
            for value, e in values.items():
                lines.append(
                    f"  {split:5s}  {value:16s} {e['original_frames'] / fps / 60:7.2f} / "
                    f"{e['frames'] / fps / 60:7.2f}"
                )
    return "\n".join(lines)


def beats_summary(prepared: list[Prepared]) -> dict:
    """The takes with a tempo: how many fit their beat grid, the fit's quartiles, and every
    take that does not fit (trained as no beat)."""
    takes = {}
    for p in prepared:
        if p.beats is not None:
            takes.setdefault(p.item.take, p.beats)
    fits = np.array([b.fit for b in takes.values()], dtype=np.float64)
    finite = fits[np.isfinite(fits)]
    return {
        "rule": "scripts/dancelm_tools/kinematic_beats.py",
        "fit_threshold": kinematic_beats.FIT_THRESHOLD,
        "takes_with_tempo": len(takes),
        "takes_with_beat": sum(b.has_beat for b in takes.values()),
        "fit_quantiles": (
            {q: round(float(np.quantile(finite, q / 100)), 3) for q in (5, 25, 50, 75, 95)}
            if finite.size
            else {}
        ),
        "no_beat_takes": sorted(t for t, b in takes.items() if not b.has_beat),
    }


def beats_table(summary: dict) -> str:
    if not summary["takes_with_tempo"]:
        return "beats: no take with a tempo"
    q = summary["fit_quantiles"]
    return (
        f"beats: {summary['takes_with_beat']} of {summary['takes_with_tempo']} takes with a "
        f"tempo fit their grid (fit >= {summary['fit_threshold']:g}); fit quantiles "
        + ", ".join(f"{k}%: {v:.2f}" for k, v in q.items())
        + f"; {len(summary['no_beat_takes'])} take(s) trained as no beat"
    )


def frames_by_category(clips: list[dict]) -> dict:
    """split -> category -> {"frames": every clip's, "original_frames": without the
    augmented copies (phase 0, not mirrored)}."""
    out = {}
    for c in clips:
        entry = out.setdefault(c["split"], {}).setdefault(
            c["category"], {"frames": 0, "original_frames": 0}
        )
        entry["frames"] += c["frames"]
        if c["augmentation"]["phase"] == 0 and not c["augmentation"]["mirrored"]:
            entry["original_frames"] += c["frames"]
    return {s: dict(sorted(cats.items())) for s, cats in out.items()}


def category_table(by_category: dict, fps: float) -> str:
    """Minutes per split and category, without and with the augmented copies."""
    lines = ["minutes by split and category (original / with augmentation):"]
    for split, cats in by_category.items():
        total = [sum(e[k] for e in cats.values()) for k in ("original_frames", "frames")]
        lines.append(f"  {split:5s}  all {total[0] / fps / 60:7.2f} / {total[1] / fps / 60:7.2f}")
        for cat, e in cats.items():
            lines.append(
                f"         {cat:12s} {e['original_frames'] / fps / 60:7.2f} / "
                f"{e['frames'] / fps / 60:7.2f}"
            )
    return "\n".join(lines)
