"""The shot list of a batch (docs/FORMAT.md, section "Shot list"): read from .json or .csv,
every row checked before anything runs.

    shots = load_shot_list("shots.csv", output_root="out", default_model="m.safetensors")

A problem in any row raises ShotListError with one message per problem, each naming the
file, the line and the field ("shots.csv, line 4, field 'frames': expected a whole number,
got 'ten'"). What can only be known inside Blender (the armature's bones, its keys) is
checked when the shot runs.

Standard library only: batch.py runs with whatever Python a farm worker has.
"""

from __future__ import annotations

import csv
import functools
import glob
import json
import os
import re
import sys
from dataclasses import asdict, dataclass, field

from dancelm_tools import addon_core, build_dir
from dancelm_tools.model_header import read_header_metadata

# Field -> what it holds. Order is the order of docs/FORMAT.md and of a CSV header.
FIELDS = (
    "shot",
    "blend",
    "armature",
    "prompt_start",
    "prompt_end",
    "frames",
    "controlled",
    "dancer",
    "genre",
    "music",
    "beats",
    "seed",
    "variations",
    "temperature",
    "top_p",
    "top_k",
    "guidance",
    "feet_on_floor",
    "rig_preset",
    "model",
    "out",
    "bvh",
    "preview",
    "preview_size",
)
REQUIRED = ("shot", "blend", "armature", "frames")
# The fields that set a conditioning group: dancelm_native.CONDITION_GROUPS without "source"
# (the corpus a take came from, not a choice for a shot). Written out because batch.py runs
# without the native module; tests/python/tools/test_shot_list.py checks that the two agree.
CONDITION_FIELDS = ("dancer", "genre", "music")
SHOT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


# The add-on's names for the BVH of each variation (OUT.bvh, OUT.v2.bvh, ...): one naming.
bvh_variation_paths = addon_core.load("variation_files").variation_paths
# The generation parameters' limits (the native module's, as the add-on defines them once):
# every row is checked against them before any shot runs.
PARAMS = addon_core.load("params").BY_NAME
# What a typed conditioning value stands for (an alias such as AIST++'s gKR for krump).
resolve_condition = addon_core.load("condition_words").resolve


class ShotListError(ValueError):
    def __init__(self, problems: list):
        super().__init__("\n".join(problems))
        self.problems = list(problems)


@dataclass
class Shot:
    """One row, checked, with every path absolute."""

    shot: str
    line: int
    blend: str
    armature: str
    frames: int
    prompt_start: int | None = None
    prompt_end: int | None = None
    controlled: list = field(default_factory=list)
    dancer: str = ""
    genre: str = ""
    music: str = ""
    beats: str = ""  # "", "scene", "markers", "tempo BPM FRAME" or "file PATH" (_beats)
    seed: int = PARAMS["seed"].default
    variations: int = PARAMS["variations"].default
    temperature: float | None = None  # None: generate.py's default
    top_p: float | None = None
    top_k: int | None = None
    guidance: float | None = None
    feet_on_floor: bool | None = None  # None: the add-on's (on)
    rig_preset: str = ""
    model: str = ""  # "": the add-on's model (preference, else bundled)
    out: str = ""
    bvh: str = ""
    preview: str = ""
    preview_size: str = ""

    def settings(self) -> dict:
        """Everything that decides the shot's outputs (not where it sits in the list)."""
        d = asdict(self)
        d.pop("line")
        return d

    def inputs(self) -> list:
        return [p for p in (self.blend, self.model) if p]

    def bvh_files(self) -> list:
        return bvh_variation_paths(self.bvh, self.variations) if self.bvh else []

    def outputs(self) -> list:
        """Every file the shot writes (the .blend, one BVH per variation, the preview)."""
        return [self.out] + self.bvh_files() + ([self.preview] if self.preview else [])


def _lowest(name: str) -> int:
    return int(PARAMS[name].min)


# --- reading rows with their line numbers --------------------------------------------------
@dataclass
class RawRow:
    line: int
    values: dict  # field -> value as written (str, or JSON's types)
    field_lines: dict  # field -> line where it is written


def read_rows(path: str) -> tuple:
    """(the rows, the problems found reading them: rows with problems are left out)."""
    name = os.path.basename(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            text = f.read()
    except OSError as e:
        raise ShotListError([f"{path}: cannot be read ({e.strerror})"]) from None
    except UnicodeDecodeError as e:
        raise ShotListError([f"{path}: not UTF-8 text ({e.reason} at byte {e.start})"]) from None
    ext = os.path.splitext(path)[1].lower()
    if ext == ".json":
        return _json_rows(text, name)
    if ext == ".csv":
        return _csv_rows(text, name)
    raise ShotListError([f"{path}: a shot list is a .json or .csv file"])


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _json_rows(text: str, name: str) -> list:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ShotListError(
            [f"{name}, line {e.lineno}, column {e.colno}: not valid JSON ({e.msg})"]
        ) from None
    if not isinstance(data, list):
        raise ShotListError(
            [f"{name}, line 1: expected a JSON array of shot objects, got a {type(data).__name__}"]
        )

    def no_duplicates(pairs):
        seen = {}
        for k, v in pairs:
            if k in seen:
                raise KeyError(k)
            seen[k] = v
        return seen

    # Walk the array again to learn where each row starts (json gives no positions).
    decoder = json.JSONDecoder(object_pairs_hook=no_duplicates)
    rows, problems = [], []
    i = _skip_space(text, 0) + 1  # past '['
    for _ in data:
        start = i = _skip_space(text, i)
        line = _line_of(text, start)
        try:
            value, end = decoder.raw_decode(text, i)
        except KeyError as e:
            problems.append(f"{name}, line {line}, field '{e.args[0]}': given twice in one shot")
            value, end = json.JSONDecoder().raw_decode(text, i)
            value = None
        if value is not None and not isinstance(value, dict):
            problems.append(
                f"{name}, line {line}: expected a shot object {{...}}, got {json.dumps(value)[:40]}"
            )
        elif value is not None:
            span = text[start:end]
            lines = {}
            for key in value:
                m = re.search(r'"' + re.escape(key) + r'"\s*:', span)
                lines[key] = line + (span.count("\n", 0, m.start()) if m else 0)
            values = {k: v for k, v in value.items() if v is not None}
            rows.append(RawRow(line, values, lines))
        i = _skip_space(text, end)
        if i < len(text) and text[i] == ",":
            i += 1
    return rows, problems


def _skip_space(text: str, i: int) -> int:
    while i < len(text) and text[i] in " \t\r\n":
        i += 1
    return i


def _csv_rows(text: str, name: str) -> list:
    reader = csv.reader(text.splitlines(keepends=True))
    header, header_line, rows, problems = None, 0, [], []
    previous_end = 0
    for cells in reader:
        line = previous_end + 1  # where this row starts (a quoted cell may span lines)
        previous_end = reader.line_num
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue  # blank lines and # comments
        if header is None:
            header, header_line = [c.strip() for c in cells], line
            for k, column in enumerate(header):
                if not column:
                    problems.append(
                        f"{name}, line {line}, column {k + 1}: the header names no field"
                    )
                elif header.index(column) != k:
                    problems.append(
                        f"{name}, line {line}, field '{column}': named twice in the header"
                    )
                elif column not in FIELDS:
                    problems.append(f"{name}, line {line}, field '{column}': {unknown_field()}")
            continue
        if len(cells) > len(header) and any(c.strip() for c in cells[len(header) :]):
            problems.append(
                f"{name}, line {line}: {len(cells)} cells, but the header (line {header_line}) "
                f"names {len(header)} fields"
            )
            continue
        values = {
            header[k]: c.strip()
            for k, c in enumerate(cells[: len(header)])
            if c.strip() and header[k] in FIELDS
        }  # an unknown column is reported once, above
        rows.append(RawRow(line, values, {k: line for k in values}))
    if header is None:
        raise ShotListError(
            [f"{name}: no header row (the first line names the fields: {', '.join(REQUIRED)}, ...)"]
        )
    return rows, problems


def unknown_field() -> str:
    return f"unknown field (fields: {', '.join(FIELDS)})"


# --- checking one value ------------------------------------------------------------------
def _text(v) -> str:
    if isinstance(v, (dict, list, bool)) or v is None:
        raise ValueError(f"expected text, got {json.dumps(v)}")
    return str(v).strip()


def _int(v, low: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, str)):
        raise ValueError(f"expected a whole number, got {json.dumps(v)}")
    try:
        n = int(v)
    except ValueError:
        raise ValueError(f"expected a whole number, got '{v}'") from None
    if low is not None and n < low:
        raise ValueError(f"expected a number of at least {low}, got {n}")
    return n


def _float(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ValueError(f"expected a number, got {json.dumps(v)}")
    try:
        x = float(v)
    except ValueError:
        raise ValueError(f"expected a number, got '{v}'") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError(f"expected a finite number, got {v}")
    return x


_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _bool(v) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    if isinstance(v, str) and v.strip().lower() in _TRUE + _FALSE:
        return v.strip().lower() in _TRUE
    raise ValueError(f"expected true or false (yes/no, on/off, 1/0), got {json.dumps(v)}")


def _joints(v) -> list:
    if isinstance(v, list):
        for x in v:
            if not isinstance(x, str):
                raise ValueError(f"expected joint names, got {json.dumps(x)}")
        items = v
    else:
        items = _text(v).replace(";", ",").split(",")
    out = []
    for j in (x.strip() for x in items):
        if j and j not in out:
            out.append(j)
    return out


def _condition(v) -> str:
    s = _text(v)
    if any(c in s for c in " :<>"):
        raise ValueError(f"'{s}' has a space, ':', '<' or '>' (a conditioning value never does)")
    return s


def _beats(v, base: str) -> str:
    """The beats a shot follows (docs/FORMAT.md 6), normalised: "" (none), "scene" (the
    scene's sound), "markers" (timeline markers), "tempo BPM FRAME" (a typed tempo, e.g.
    `118@12`: 118 BPM with a beat on scene frame 12; `118` alone: on the scene's frame 1) or
    "file PATH" (any other text: a file of beat times, relative to the shot list's folder)."""
    text = _text(v)
    if text.lower() in ("", "none"):
        return ""
    if text.lower() in ("scene", "markers"):
        return text.lower()
    m = re.fullmatch(r"([0-9]+(?:\.[0-9]*)?)(?:@(-?[0-9]+(?:\.[0-9]*)?))?", text)
    if m:
        bpm, frame = float(m[1]), float(m[2]) if m[2] is not None else 1.0
        if not 0 < bpm <= 1000:
            raise ValueError(f"a tempo of more than 0 and at most 1000 BPM, got {bpm:g}")
        return f"tempo {bpm:g} {frame:g}"
    path = _path(text, base)
    if not os.path.isfile(path):
        raise ValueError(
            f"'{text}' is not none, scene, markers, a tempo (BPM or BPM@FRAME) or an existing "
            "file of beat times"
        )
    return f"file {path}"


def _size(v) -> str:
    s = _text(v).lower()
    m = re.fullmatch(r"(\d+)x(\d+)", s)
    if not m:
        raise ValueError(f"expected WIDTHxHEIGHT, e.g. 480x360, got '{s}'")
    if int(m.group(1)) < 16 or int(m.group(2)) < 16:
        raise ValueError(f"preview size {s} is too small (16x16 at least)")
    return s


def _path(v, base: str, suffix: str = "") -> str:
    s = _text(v)
    if suffix and not s.lower().endswith(suffix):
        raise ValueError(f"expected a {suffix} file, got '{s}'")
    return os.path.normpath(os.path.join(base, os.path.expanduser(s)))


# --- what the model knows ------------------------------------------------------------------
_vocabulary_cache: dict = {}


def model_vocabulary(path: str) -> tuple:
    """(joints the model generates, conditioning group -> values), read from the model
    file's header (docs/FORMAT.md, "Model file") without loading its weights."""
    st = os.stat(path)
    key = (path, st.st_mtime_ns, st.st_size)
    if key not in _vocabulary_cache:
        meta = read_header_metadata(path)
        try:
            spec = json.loads(meta["tokenizer"])
            _vocabulary_cache[key] = (list(spec["joints"]), dict(spec["conditions"]))
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(
                f"not a dancelm model file (its header lacks the tokenizer spec: {e})"
            ) from None
    return _vocabulary_cache[key]


@functools.cache
def smpl_joint_names() -> tuple | None:
    """The SMPL joint names, from the native module (one list for the whole project): as
    imported, else the one built in this checkout's build folder ($DANCELM_BUILD_DIR,
    default build/), loaded from its file as the add-on's native_loader does. None where
    there is none (a farm worker's own python3 may have no native module, or no numpy for
    it): the controlled joints are then checked against the model's joints only, and by
    generate.py."""
    try:
        import dancelm_native
    except ImportError:
        found = sorted(glob.glob(os.path.join(build_dir(), "dancelm_native*.so")))
        if not found:
            return None
        try:
            dancelm_native = _load_native(found[0])
        except ImportError:
            return None
    return tuple(dancelm_native.smpl_joint_names())


def _load_native(path: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location("dancelm_native", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["dancelm_native"] = module
    return module


# --- the whole list ------------------------------------------------------------------------
def load_shot_list(path: str, output_root: str | None = None, default_model: str = "") -> list:
    """The checked shots of a shot list. Inputs (blend, model) are relative to the shot
    list's folder, outputs (out, bvh, preview) to `output_root` (default: that folder too).
    `default_model` is the model of the rows that name none."""
    name = os.path.basename(path)
    here = os.path.dirname(os.path.abspath(path))
    root = os.path.abspath(output_root) if output_root else here
    rows, problems = read_rows(path)
    shots = []
    if not rows and not problems:
        raise ShotListError([f"{name}: no shots in it"])
    for row in rows:
        shot = _check_row(row, name, here, root, default_model, problems)
        if shot is not None:
            shots.append(shot)
    _check_across_rows(shots, name, problems)
    if problems:
        raise ShotListError(problems)
    return shots


def _check_row(row: RawRow, name: str, here: str, root: str, default_model: str, problems: list):
    before = len(problems)

    def where(f):
        return f"{name}, line {row.field_lines.get(f, row.line)}, field '{f}'"

    for f in row.values:
        if f not in FIELDS:
            problems.append(f"{where(f)}: {unknown_field()}")
    for f in REQUIRED:
        if f not in row.values:
            problems.append(
                f"{name}, line {row.line}, field '{f}': missing (every shot needs "
                f"{', '.join(REQUIRED)})"
            )
    v = {}
    parsers = {
        "shot": _text,
        "armature": _text,
        "rig_preset": _text,
        "frames": lambda x: _int(x, _lowest("frames")),
        "variations": lambda x: _int(x, _lowest("variations")),
        "seed": lambda x: _int(x, _lowest("seed")),
        "top_k": lambda x: _int(x, _lowest("top_k")),
        "prompt_start": _int,
        "prompt_end": _int,
        "temperature": _float,
        "top_p": _float,
        "guidance": _float,
        "feet_on_floor": _bool,
        "controlled": _joints,
        "dancer": _condition,
        "genre": _condition,
        "music": _condition,
        "beats": lambda x: _beats(x, here),
        "preview_size": _size,
        "blend": lambda x: _path(x, here, ".blend"),
        "model": lambda x: _path(x, here),
        "out": lambda x: _path(x, root, ".blend"),
        "bvh": lambda x: _path(x, root, ".bvh"),
        "preview": lambda x: _path(x, root, ".mp4"),
    }
    for f, parse in parsers.items():
        if f in row.values:
            try:
                v[f] = parse(row.values[f])
            except ValueError as e:
                problems.append(f"{where(f)}: {e}")
    if "shot" in v and not SHOT_ID.match(v["shot"]):
        problems.append(
            f"{where('shot')}: '{v['shot']}' is not a shot name (letters, digits, '.', '_', '-'; "
            "it names the shot's log and default outputs)"
        )
    if "temperature" in v and not v["temperature"] >= PARAMS["temperature"].min:  # 0: greedy
        low = PARAMS["temperature"].min
        problems.append(
            f"{where('temperature')}: expected a number >= {low:g}, got {v['temperature']:g}"
        )
    if "variations" in v and v["variations"] > PARAMS["variations"].max:
        high = PARAMS["variations"].max
        problems.append(
            f"{where('variations')}: expected a number of at most {high}, got {v['variations']}"
        )
    # top-p's lower end is open (the native sampler's 0 < p <= 1; params gives it as min 0).
    if "top_p" in v and not PARAMS["top_p"].min < v["top_p"] <= PARAMS["top_p"].max:
        problems.append(f"{where('top_p')}: expected a number in (0, 1], got {v['top_p']:g}")
    g = PARAMS["guidance"]
    if "guidance" in v and not g.min <= v["guidance"] <= g.max:
        problems.append(
            f"{where('guidance')}: expected a number from {g.min:g} to {g.max:g} (1: none), "
            f"got {v['guidance']:g}"
        )
    if "prompt_start" in v and "prompt_end" in v and v["prompt_start"] > v["prompt_end"]:
        problems.append(
            f"{where('prompt_end')}: the prompt ends (frame {v['prompt_end']}) before it "
            f"starts (frame {v['prompt_start']})"
        )
    if "blend" in v and not os.path.isfile(v["blend"]):
        problems.append(f"{where('blend')}: no such file '{v['blend']}'")
    if "model" not in v and default_model:
        v["model"] = os.path.abspath(default_model)
        row.field_lines.setdefault("model", row.line)
    if v.get("model"):
        _check_against_model(v, where, problems)
    joints = smpl_joint_names() if "controlled" in v else None
    if joints is not None:
        for j in v["controlled"]:
            if j != "root" and j not in joints:
                problems.append(f"{where('controlled')}: '{j}' is not an SMPL joint (or 'root')")
    if "preview_size" in v and "preview" not in v:
        problems.append(f"{where('preview_size')}: given without a 'preview' to render")
    if len(problems) > before:
        return None
    v.setdefault("out", os.path.join(root, f"{v['shot']}.blend"))
    return Shot(line=row.line, **v)


def _check_against_model(v: dict, where, problems: list) -> None:
    path = v["model"]
    if not os.path.isfile(path):
        problems.append(f"{where('model')}: no such file '{path}'")
        return
    try:
        joints, conditions = model_vocabulary(path)
    except (OSError, ValueError) as e:
        problems.append(f"{where('model')}: '{path}' cannot be read: {e}")
        return
    model = os.path.basename(path)
    for group in CONDITION_FIELDS:
        value = v.get(group, "")
        known = conditions.get(group, ["none"])
        if value and resolve_condition(group, value, known) not in known:
            problems.append(
                f"{where(group)}: unknown {group} '{value}' for model {model} "
                f"(known: {', '.join(conditions.get(group, ['none']))})"
            )
    smpl = smpl_joint_names()  # an unknown joint is reported as not SMPL, where that is known
    for j in v.get("controlled", []):
        if j != "root" and j not in joints and (smpl is None or j in smpl):
            problems.append(
                f"{where('controlled')}: '{j}' is not a joint model {model} generates "
                f"(controllable: root, {', '.join(joints)})"
            )


def _check_across_rows(shots: list, name: str, problems: list) -> None:
    first_line, writer = {}, {}
    for s in shots:
        if s.shot in first_line:
            problems.append(
                f"{name}, line {s.line}, field 'shot': '{s.shot}' is already the name of the "
                f"shot on line {first_line[s.shot]}"
            )
        first_line.setdefault(s.shot, s.line)
    inputs = {os.path.realpath(p): s for s in shots for p in [s.blend]}
    for s in shots:
        for label, path in (
            [("out", s.out)]
            + [("bvh", p) for p in s.bvh_files()]
            + [("preview", s.preview)] * bool(s.preview)
        ):
            real = os.path.realpath(path)
            if real in inputs:
                problems.append(
                    f"{name}, line {s.line}, field '{label}': '{path}' is the scene of shot "
                    f"'{inputs[real].shot}' (an input is never overwritten)"
                )
            elif real in writer and writer[real] != (s.shot, label):
                other, other_label = writer[real]
                problems.append(
                    f"{name}, line {s.line}, field '{label}': '{path}' is also written by shot "
                    f"'{other}' ({other_label})"
                )
            writer.setdefault(real, (s.shot, label))
