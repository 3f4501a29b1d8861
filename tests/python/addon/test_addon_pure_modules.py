"""The add-on's bpy-free modules (rig presets and auto-detection, the timeline between scene
and model fps), imported in plain Python."""

import re

import pytest

import dancelm_native
from dancelm.core import mapping, timeline


def test_smpl_names_and_meshcapade_names_detect_as_smpl():
    plain = mapping.detect(mapping.SMPL_JOINTS)
    assert plain.preset == "SMPL" and plain.count == 24 and plain.missing == []
    meshcapade = [
        "m_avg_" + n
        for n in (
            "Pelvis",
            "L_Hip",
            "R_Hip",
            "Spine1",
            "L_Knee",
            "R_Knee",
            "Spine2",
            "L_Ankle",
            "R_Ankle",
            "Spine3",
            "L_Foot",
            "R_Foot",
            "Neck",
            "L_Collar",
            "R_Collar",
            "Head",
            "L_Shoulder",
            "R_Shoulder",
            "L_Elbow",
            "R_Elbow",
            "L_Wrist",
            "R_Wrist",
            "L_Hand",
            "R_Hand",
        )
    ]
    m = mapping.detect(meshcapade)
    assert m.count == 24 and m.bones["left_hip"] == "m_avg_L_Hip"
    assert m.rig_joints()[0] == "m_avg_Pelvis" and len(m.rig_joints()) == 24


def test_partial_and_unknown_rigs_are_reported():
    partial = mapping.detect(["pelvis", "left_hip", "spine1", "Bone"])
    assert partial.count == 3 and "right_hip" in partial.missing
    assert "3 of 24" in partial.summary()
    none = mapping.detect(["Bone", "Bone.001"])
    assert none.preset == "" and none.count == 0
    with pytest.raises(ValueError, match="unknown rig preset"):
        mapping.mapping_for(["pelvis"], "Nope")


def test_presets_are_the_engines_profiles_and_each_detects_by_its_own_names():
    # The rig families are data of the native mapping engine; each one's first names map it.
    assert [p["name"] for p in dancelm_native.rig_profiles()] == list(mapping.PRESETS)
    for name, preset in mapping.PRESETS.items():
        bones = [names[0] for names in preset.joints.values()]
        assert mapping.resolve(bones, preset).count == len(preset.joints), name


def test_timeline_between_scene_and_model_fps():
    t = timeline.make_timeline(1, 24, 48, 24.0, 30.0)
    assert t.step == pytest.approx(0.8)
    times = t.prompt_times()
    assert times[-1] == 24 and times[0] >= 1 and t.prompt_frames == 29
    assert (
        t.model_frames == 61
    )  # 48 scene frames = 60 model frames, plus one to interpolate the last
    control = t.control_times()
    assert len(control) == t.prompt_frames + t.model_frames
    assert control[t.prompt_frames] == pytest.approx(24.8)
    assert control[-1] >= 24 + 48
    assert t.output_frames() == list(range(25, 73))
    same = timeline.make_timeline(1, 30, 30, 30.0, 30.0)
    assert same.prompt_frames == 30 and same.model_frames == 31
    for bad in ((10, 5, 10, 30.0), (1, 10, 0, 30.0), (1, 10, 10, 0.0)):
        with pytest.raises(ValueError):
            timeline.make_timeline(*bad, 30.0)


def test_one_detect_gives_the_full_mapping_and_its_json_form(tmp_path):
    """mapping.detect is the only detection: priority among near-equal presets, chains and the
    JSON form of a rig map (files written before root_motion existed load too)."""
    daz = [
        "hip",
        "abdomenLower",
        "abdomenUpper",
        "chestLower",
        "chestUpper",
        "neckLower",
        "neckUpper",
        "head",
        "lThighBend",
        "lThighTwist",
        "lShin",
        "lFoot",
    ]
    m = mapping.detect(daz)
    assert m.preset == "Daz Genesis" and m.source == "auto"
    assert m.chains == {
        "spine3": ["chestUpper"],
        "neck": ["neckUpper"],
        "left_hip": ["lThighTwist"],
    }
    assert "right_hip" in m.missing and any(n.startswith("not on this rig") for n in m.notes)
    path = tmp_path / "daz.json"
    mapping.save_json(str(path), m)
    back = mapping.load_json(str(path), daz)
    assert (back.bones, back.chains, back.source) == (m.bones, m.chains, "file")
    old = mapping.to_dict(m)
    del old["root_motion"]
    assert mapping.from_dict(old, daz).bones == m.bones
    with pytest.raises(ValueError, match="'nope' is not an SMPL joint"):
        mapping.from_dict(dict(old, joints={"nope": "hip"}))
    with pytest.raises(ValueError, match="which the armature does not have"):
        mapping.from_dict(old, ["hip"])


def test_generation_parameters_match_the_native_sampler_and_settings():
    """core/params keeps a copy of the native sampling settings (defaults, limits,
    descriptions of SAMPLING_SETTINGS, the one definition); every native setting is in it,
    equal, and job.Settings defaults to them."""
    import dancelm_native
    from dancelm.core import params

    table = {s["name"]: s for s in dancelm_native.SAMPLING_SETTINGS}
    assert set(table) <= set(params.BY_NAME), "native settings missing from core/params"
    for name, native in table.items():
        mine = params.BY_NAME[name]
        assert mine.type.__name__ == native["type"], name
        assert mine.default == native["default"], name
        assert mine.min == native["min"], name
        assert mine.max == native["max"], name
        assert mine.description == native["description"], name
    assert set(params.BY_NAME) - set(table) == {"frames"}, "a setting not in the native table"
    settings = params.Settings()
    others = [p for p in params.PARAMS if p.name != "guidance"]
    assert {p.name: getattr(settings, p.name) for p in others} == {
        p.name: p.default for p in others
    }
    assert settings.guidance is None  # not given: the model file's recommended scale


def test_sampling_settings_reach_model_generate_and_the_cli(tmp_path, dancelm_cli):
    """Model.generate and `dancelm generate` take their defaults from the native table: a run
    with no settings equals a run with the table's defaults given, and the CLI's help lists
    every setting with its default."""
    import subprocess

    import numpy as np
    from frame_model_testing import write_spread_frame_model

    import dancelm_native

    table = {s["name"]: s for s in dancelm_native.SAMPLING_SETTINGS}
    assert table["variations"]["max"] == 64
    assert table["top_p"]["min_exclusive"] and not table["temperature"]["min_exclusive"]
    path = tmp_path / "tiny.safetensors"
    write_spread_frame_model(path, "frame-tiny", seed=3)
    model = dancelm_native.Model.load(str(path))
    plain = model.generate(12)
    given = model.generate(12, **{name: s["default"] for name, s in table.items()})
    assert len(plain) == len(given) == table["variations"]["default"]
    np.testing.assert_array_equal(plain[0].rotations, given[0].rotations)
    hotter = model.generate(12, temperature=table["temperature"]["default"] + 1.5)
    assert not np.array_equal(plain[0].rotations, hotter[0].rotations)
    help_text = subprocess.run(
        [str(dancelm_cli), "generate", "--help"], capture_output=True, text=True, check=True
    ).stdout
    for s in table.values():
        if s["type"] == "bool":  # --NAME / --no-NAME
            on = "on" if s["default"] else "off"
            assert f"--{s['cli']} / --no-{s['cli']} (default {on})" in help_text, s["name"]
        else:
            assert f"--{s['cli']} (default {s['default']:g})" in help_text, s["name"]


def test_core_imports_without_bpy_and_a_missing_native_module_is_named(repo_root, tmp_path):
    """Nothing under dancelm/core imports bpy (this interpreter has none); without the native
    module, importing the add-on says where it looked."""
    import subprocess
    import sys

    import dancelm

    assert dancelm.bpy is None
    core = repo_root / "addon" / "dancelm" / "core"
    imports_bpy = re.compile(r"^\s*(import|from) bpy", re.M)
    assert not [f.name for f in core.glob("*.py") if imports_bpy.search(f.read_text())]
    env = {
        "PATH": "/usr/bin:/bin",
        "DANCELM_BUILD_DIR": str(tmp_path),
        "PYTHONPATH": str(repo_root / "addon"),
    }
    done = subprocess.run(
        [sys.executable, "-c", "import dancelm"],
        capture_output=True,
        text=True,
        env=env,
        cwd=str(tmp_path),
    )
    assert done.returncode != 0
    assert (
        "NativeModuleMissing: dancelm: the native module dancelm_native was not found"
        in done.stderr
    )
    assert str(tmp_path) in done.stderr
