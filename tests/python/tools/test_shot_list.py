"""The shot list (scripts/dancelm_tools/shot_list.py, docs/FORMAT.md "Shot list"): .csv and
.json read alike, paths resolved, every bad row reported with its line and field, checked against
the model's vocabulary when the row names a model."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

from dancelm_tools.farm.shot_list import FIELDS, ShotListError, load_shot_list, model_vocabulary


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A tiny random model whose vocabulary has genres and dancers (scripts/make_model.py)."""
    import dancelm_native as dn
    from dancelm_tools.random_model import make_model

    spec = json.loads(dn.default_spec_json())
    spec["conditions"] = {
        "dancer": ["none", "d01"],
        "genre": ["none", "salsa", "hiphop"],
        "music": ["none"],
        "source": ["none"],
    }
    path = tmp_path_factory.mktemp("model") / "tiny.safetensors"
    make_model("tiny", 1, str(path), json.dumps(spec))
    return path


@pytest.fixture
def scene(tmp_path):
    """Shot lists only need the scene file to exist (Blender reads it when the shot runs)."""
    (tmp_path / "scenes").mkdir()
    path = tmp_path / "scenes" / "a.blend"
    path.write_bytes(b"BLENDER-v304")
    return path


CSV = """\
# a comment line, and a blank one below

shot,blend,armature,prompt_start,prompt_end,frames,controlled,genre,dancer,seed,variations,model,out,bvh,preview,preview_size
sh010,scenes/a.blend,Armature,1,24,120,"left_shoulder,left_elbow",salsa,d01,3,2,MODEL,sh010/out.blend,sh010/out.bvh,sh010/out.mp4,96x72
sh020,scenes/a.blend,Rig,,,48,left_elbow;root,,,,,,,,,
"""


def write(tmp_path, name, text, model):
    path = tmp_path / name
    path.write_text(text.replace("MODEL", str(model)))
    return path


def test_csv_rows_resolved_with_defaults(tmp_path, scene, model):
    shots = load_shot_list(
        str(write(tmp_path, "shots.csv", CSV, model)), output_root=str(tmp_path / "out")
    )
    a, b = shots
    assert (a.shot, a.line, a.armature, a.frames, a.prompt_start, a.prompt_end) == (
        "sh010",
        4,
        "Armature",
        120,
        1,
        24,
    )
    assert a.controlled == ["left_shoulder", "left_elbow"] and (a.genre, a.dancer) == (
        "salsa",
        "d01",
    )
    assert (a.seed, a.variations, a.model) == (3, 2, str(model))
    assert a.blend == str(scene)  # inputs: relative to the shot list's folder
    assert a.out == str(tmp_path / "out" / "sh010" / "out.blend")  # outputs: to the output root
    assert a.bvh_files() == [
        str(tmp_path / "out" / "sh010" / "out.bvh"),
        str(tmp_path / "out" / "sh010" / "out.v2.bvh"),
    ]
    assert a.outputs() == [a.out] + a.bvh_files() + [str(tmp_path / "out" / "sh010" / "out.mp4")]
    assert a.preview_size == "96x72"
    # Defaults: the scene's range, seed 0, one variation, <output root>/<shot>.blend, no BVH or
    # preview.
    assert (b.prompt_start, b.prompt_end, b.seed, b.variations, b.model, b.bvh, b.preview) == (
        None,
        None,
        0,
        1,
        "",
        "",
        "",
    )
    assert b.controlled == ["left_elbow", "root"] and b.out == str(tmp_path / "out" / "sh020.blend")


def test_json_list_gives_the_same_shots_as_csv(tmp_path, scene, model):
    rows = [
        {
            "shot": "sh010",
            "blend": "scenes/a.blend",
            "armature": "Armature",
            "prompt_start": 1,
            "prompt_end": 24,
            "frames": 120,
            "controlled": ["left_shoulder", "left_elbow"],
            "genre": "salsa",
            "dancer": "d01",
            "seed": 3,
            "variations": 2,
            "model": str(model),
            "out": "sh010/out.blend",
            "bvh": "sh010/out.bvh",
            "preview": "sh010/out.mp4",
            "preview_size": "96x72",
        },
        {
            "shot": "sh020",
            "blend": "scenes/a.blend",
            "armature": "Rig",
            "frames": 48,
            "controlled": "left_elbow;root",
            "genre": None,
        },
    ]
    text = json.dumps(rows, indent=2)
    from_json = load_shot_list(
        str(write(tmp_path, "shots.json", text, model)), output_root=str(tmp_path / "out")
    )
    from_csv = load_shot_list(
        str(write(tmp_path, "shots.csv", CSV, model)), output_root=str(tmp_path / "out")
    )
    assert [s.settings() for s in from_json] == [s.settings() for s in from_csv]
    second = text[: text.index('"sh020"')].count(
        "\n"
    )  # the line before "shot": "sh020", the object's {
    assert [s.line for s in from_json] == [2, second]


def test_default_output_root_and_default_model(tmp_path, scene, model):
    path = write(
        tmp_path,
        "shots.csv",
        "shot,blend,armature,frames,genre\nx,scenes/a.blend,A,5,hiphop\n",
        model,
    )
    (shot,) = load_shot_list(str(path), default_model=str(model))
    assert shot.out == str(tmp_path / "x.blend") and shot.model == str(model)


def problems_of(path, **kw) -> list:
    with pytest.raises(ShotListError) as e:
        load_shot_list(str(path), **kw)
    return e.value.problems


def test_bad_csv_rows_reported_with_line_and_field(tmp_path, scene, model):
    text = (
        "shot,blend,armature,frames,controlled,genre,seed,variations,"
        "top_p,model,genere\n"  # 1: a typo
        "ok,scenes/a.blend,A,10,,,,,,MODEL,\n"  # 2: fine
        "n1,scenes/a.blend,A,ten,,,,,,,\n"  # 3
        "n2,scenes/missing.blend,,0,left_elbw,,-1,0,1.5,,\n"  # 4: seven problems
        'n3,scenes/a.blend,A,10,"left_wrist,\n'  # 5-6: a cell on two lines
        'left_elbow",polka,,,,MODEL,\n'
        "ok,scenes/a.blend,A,10,,,,,,,\n"  # 7: name taken
        "n4,scenes/a.blend,A,10,,,,,,,,extra\n"  # 8: a cell too many
    )
    problems = problems_of(write(tmp_path, "shots.csv", text, model))
    expected = [
        "shots.csv, line 1, field 'genere': unknown field",
        "shots.csv, line 3, field 'frames': expected a whole number, got 'ten'",
        "shots.csv, line 4, field 'armature': missing",
        "shots.csv, line 4, field 'frames': expected a number of at least 1, got 0",
        "shots.csv, line 4, field 'seed': expected a number of at least 0, got -1",
        "shots.csv, line 4, field 'variations': expected a number of at least 1, got 0",
        "shots.csv, line 4, field 'top_p': expected a number in (0, 1], got 1.5",
        f"shots.csv, line 4, field 'blend': no such file '{tmp_path / 'scenes' / 'missing.blend'}'",
        "shots.csv, line 4, field 'controlled': 'left_elbw' is not an SMPL joint (or 'root')",
        "shots.csv, line 5, field 'genre': unknown genre 'polka' for model tiny.safetensors "
        "(known: none, salsa, hiphop)",
        "shots.csv, line 5, field 'controlled': 'left_wrist' is not a joint model "
        "tiny.safetensors generates",
        "shots.csv, line 8: 12 cells, but the header (line 1) names 11 fields",
        "shots.csv, line 7, field 'shot': 'ok' is already the name of the shot on line 2",
    ]
    for want in expected:
        assert sum(p.startswith(want) for p in problems) == 1, (want, problems)
    assert len(problems) == len(expected), problems


def test_limits_are_the_generation_parameters_of_the_addon(tmp_path, scene, model):
    """The shot list checks the limits the add-on defines once (addon/dancelm/core/params.py,
    the native module's): at most 64 variations, temperature 0 (greedy) allowed."""
    from dancelm_tools.farm.shot_list import PARAMS

    top = int(PARAMS["variations"].max)
    text = (
        "shot,blend,armature,frames,variations,temperature\n"
        f"a,scenes/a.blend,A,10,{top},0\n"
        f"b,scenes/a.blend,A,10,{top + 1},-0.5\n"
    )
    problems = problems_of(write(tmp_path, "shots.csv", text, model))
    assert problems == [
        "shots.csv, line 3, field 'temperature': expected a number >= 0, got -0.5",
        f"shots.csv, line 3, field 'variations': expected a number of at most {top}, got {top + 1}",
    ]


def test_unknown_field_named_with_the_known_ones(tmp_path, scene, model):
    problems = problems_of(
        write(
            tmp_path,
            "shots.csv",
            "shot,blend,armature,frames,genere\nx,scenes/a.blend,A,5,salsa\n",
            model,
        )
    )
    assert problems == [
        f"shots.csv, line 1, field 'genere': unknown field (fields: {', '.join(FIELDS)})"
    ]
    text = (
        '[{"shot": "x", "blend": "scenes/a.blend",\n'
        '  "armature": "A", "frames": 5, "genere": "salsa"}]'
    )
    problems = problems_of(write(tmp_path, "shots.json", text, model))
    assert problems == [
        f"shots.json, line 2, field 'genere': unknown field (fields: {', '.join(FIELDS)})"
    ]


def test_bad_json_rows_reported_with_line_and_field(tmp_path, scene, model):
    text = """[
  {"shot": "a", "blend": "scenes/a.blend", "armature": "A", "frames": 10},
  {"shot": "b",
   "blend": "scenes/a.blend",
   "armature": "A",
   "frames": 2.5,
   "controlled": ["left_elbow", 3]},
  "not a shot",
  {"shot": "c", "blend": "scenes/a.blend", "armature": "A", "frames": 4, "frames": 5},
  {"shot": "d", "blend": "scenes/a.blend", "armature": "A", "frames": 4,
   "model": "MODEL", "dancer": "d09"}
]"""
    problems = problems_of(write(tmp_path, "shots.json", text, model))
    assert problems == [
        'shots.json, line 8: expected a shot object {...}, got "not a shot"',
        "shots.json, line 9, field 'frames': given twice in one shot",
        "shots.json, line 6, field 'frames': expected a whole number, got 2.5",
        "shots.json, line 7, field 'controlled': expected joint names, got 3",
        "shots.json, line 11, field 'dancer': unknown dancer 'd09' for model tiny.safetensors "
        "(known: none, d01)",
    ]


def test_json_syntax_error_has_line_and_column(tmp_path, model):
    problems = problems_of(
        write(tmp_path, "shots.json", '[\n  {"shot": "a",\n   "frames": }\n]', model)
    )
    assert problems == ["shots.json, line 3, column 14: not valid JSON (Expecting value)"]
    problems = problems_of(write(tmp_path, "shots.json", '{"shot": "a"}', model))
    assert problems == ["shots.json, line 1: expected a JSON array of shot objects, got a dict"]


def test_outputs_never_overwrite_an_input_or_each_other(tmp_path, scene, model):
    text = (
        "shot,blend,armature,frames,out,bvh,variations\n"
        "a,scenes/a.blend,A,5,scenes/a.blend,,\n"  # its own scene
        "b,scenes/a.blend,A,5,b.blend,shared.bvh,2\n"  # writes shared.bvh and shared.v2.bvh
        "c,scenes/a.blend,A,5,c.blend,shared.v2.bvh,\n"
    )  # ... which c writes too
    problems = problems_of(write(tmp_path, "shots.csv", text, model))
    assert problems == [
        f"shots.csv, line 2, field 'out': '{scene}' is the scene of shot 'c' "
        "(an input is never overwritten)",
        f"shots.csv, line 4, field 'bvh': '{tmp_path / 'shared.v2.bvh'}' "
        "is also written by shot 'b' (bvh)",
    ]


def test_model_that_is_not_a_model_file(tmp_path, scene, model):
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all")
    problems = problems_of(
        write(
            tmp_path,
            "shots.csv",
            f"shot,blend,armature,frames,model\nx,scenes/a.blend,A,5,{junk}\n",
            model,
        )
    )
    assert len(problems) == 1 and problems[0].startswith(
        f"shots.csv, line 2, field 'model': '{junk}' cannot be read"
    )


def test_other_formats_and_empty_lists_refused(tmp_path, model):
    assert problems_of(write(tmp_path, "shots.txt", "x", model))[0].endswith(
        "a shot list is a .json or .csv file"
    )
    assert problems_of(write(tmp_path, "shots.json", "[]", model)) == ["shots.json: no shots in it"]
    assert problems_of(write(tmp_path, "shots.csv", "# nothing\n", model))[0].startswith(
        "shots.csv: no header row"
    )


def test_condition_fields_are_the_native_groups_a_shot_chooses():
    import dancelm_native as dn
    from dancelm_tools.farm.shot_list import CONDITION_FIELDS

    assert CONDITION_FIELDS == tuple(g for g in dn.CONDITION_GROUPS if g != "source")
    assert set(CONDITION_FIELDS) <= set(FIELDS)


def test_without_the_native_module_joints_are_checked_against_the_model(tmp_path, scene, model):
    """batch.py on a farm worker's own python3: no dancelm_native to import, none built."""
    shots = write(
        tmp_path,
        "shots.csv",
        "shot,blend,armature,frames,controlled\nx,scenes/a.blend,A,5,left_elbw\n",
        model,
    )
    code = (
        "import sys; from dancelm_tools.farm.shot_list import ShotListError, load_shot_list\n"
        "try:\n    load_shot_list(sys.argv[1], None, sys.argv[2])\n"
        "except ShotListError as e:\n    print('\\n'.join(e.problems))\n"
    )
    env = {
        "PATH": os.environ["PATH"],
        "DANCELM_BUILD_DIR": str(tmp_path / "no-build"),
        "PYTHONPATH": str(REPO_ROOT / "scripts"),
    }
    done = subprocess.run(
        [sys.executable, "-c", code, str(shots), str(model)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "shots.csv, line 2, field 'controlled': 'left_elbw' is not a joint model "
        f"tiny.safetensors generates (controllable: root, "
        f"{', '.join(model_vocabulary(str(model))[0])})"
    ]
