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
    """core/params is the add-on's one definition; its sampling defaults are those of the
    native Model.generate (read from its signature), and job.Settings defaults to them."""
    import dancelm_native
    from dancelm.core import params

    signature = dancelm_native.Model.generate.__doc__.splitlines()[0]
    native_defaults = {
        name: float(value) for name, value in re.findall(r"(\w+): [^=,]+ = (-?[\d.]+)", signature)
    }
    for name in ("seed", "variations", "temperature", "top_k", "top_p"):
        assert params.BY_NAME[name].default == pytest.approx(native_defaults[name]), name
    settings = params.Settings()
    assert {p.name: getattr(settings, p.name) for p in params.PARAMS} == {
        p.name: p.default for p in params.PARAMS
    }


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
    code = "import sys; sys.path.insert(0, sys.argv[1]); import dancelm"
    env = {"PATH": "/usr/bin:/bin", "DANCELM_BUILD_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", code, str(repo_root / "addon")],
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
