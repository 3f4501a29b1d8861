"""scripts/blender/generate.py, the headless batch: a continuation saved as .blend, with a BVH and a
preview video rendered without a GPU; bad arguments end with one line and exit code 2."""

from conftest import REPO

GENERATE = REPO / "scripts" / "blender" / "generate.py"


def _batch_command(blender, scene, *args):
    if blender.name == "blender-3.4":  # the documented form: Blender opens the scene
        return ["blender", "--background", str(scene), "--python", str(GENERATE), "--", *args]
    return blender.command(GENERATE, "--scene", str(scene), *args)


def test_batch_writes_blend_bvh_and_video(blender, addon_zip, tiny_model, tmp_path):
    scene = tmp_path / "scene.blend"
    blender.scenario(
        "make_scene", {"zip": str(addon_zip), "blend": str(scene), "fps": 24}, tmp_path
    )
    out, bvh, video = tmp_path / "out.blend", tmp_path / "out.bvh", tmp_path / "out.mp4"
    done = blender.run(
        _batch_command(
            blender,
            scene,
            "--armature",
            "Armature",
            "--frames",
            "12",
            "--controlled",
            "left_shoulder,left_elbow",
            "--genre",
            "hiphop",
            "--seed",
            "2",
            "--model",
            str(tiny_model),
            "--threads",
            "1",
            "--out",
            str(out),
            "--bvh",
            str(bvh),
            "--render",
            str(video),
            "--render-size",
            "96x72",
            "--render-from",
            "20",
        ),
        tmp_path / f"home-{blender.name}",
    )
    assert done.returncode == 0, done.stderr[-3000:]
    for path in (out, bvh, video):
        assert path.exists() and path.stat().st_size > 0, path
    assert video.read_bytes()[4:8] == b"ftyp", "not an mp4 file"
    assert bvh.read_text().startswith("HIERARCHY") and "Frames: 12" in bvh.read_text()
    assert "generation took" in done.stdout

    r = blender.scenario("inspect_result", {"blend": str(out), "armature": "Armature"}, tmp_path)
    assert r["assigned"] == "ArmatureAction.dancelm.s2.v1"
    assert r["actions"] == ["ArmatureAction", "ArmatureAction.dancelm.s2.v1"]
    assert r["generated"] == [25, 36]
    assert r["fake_user"] and r["source_kept"]


def test_batch_bad_arguments(blender, addon_zip, tiny_model, tmp_path):
    scene = tmp_path / "scene.blend"
    blender.scenario("make_scene", {"zip": str(addon_zip), "blend": str(scene)}, tmp_path)
    home = tmp_path / f"home-{blender.name}"
    cases = {
        "missing --frames": (
            ["--armature", "Armature", "--out", str(tmp_path / "o.blend")],
            "--frames",
        ),
        "frames not a number": (
            ["--armature", "Armature", "--frames", "ten", "--out", str(tmp_path / "o.blend")],
            "expected a whole number",
        ),
        "unknown armature": (
            ["--armature", "Nobody", "--frames", "5", "--out", str(tmp_path / "o.blend")],
            "no armature named 'Nobody'",
        ),
        "unknown genre": (
            [
                "--armature",
                "Armature",
                "--frames",
                "5",
                "--genre",
                "polka",
                "--model",
                str(tiny_model),
                "--out",
                str(tmp_path / "o.blend"),
            ],
            "unknown genre 'polka'",
        ),
        "out folder missing": (
            [
                "--armature",
                "Armature",
                "--frames",
                "5",
                "--out",
                str(tmp_path / "nowhere" / "o.blend"),
            ],
            "does not exist",
        ),
    }
    for case, (args, expected) in cases.items():
        done = blender.run(_batch_command(blender, scene, *args), home)
        assert done.returncode == 2, (case, done.returncode, done.stderr[-2000:])
        errors = [
            line for line in done.stderr.splitlines() if line.startswith("generate.py: error:")
        ]
        assert len(errors) == 1 and expected in errors[0], (case, done.stderr[-2000:])
        assert not (tmp_path / "o.blend").exists()
