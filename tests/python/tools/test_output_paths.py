"""Outputs are checked before the work: the rules (a file's folder exists and takes a new
file, a file's name is not a folder, a run folder exists or can be made), the same in the
CLI (native/core/base/output_path.h) and in Python (addon/dancelm/core/output_paths.py,
which dancelm_tools.output_paths loads), and every writer refusing a bad output at once
with the path in the error, long before the work it would have done. And the one temporary
name a file is written under before its rename, the same on both sides."""

import os
import subprocess
import sys
import time

import pytest

import dancelm_native as dn
from dancelm_tools import REPO, SCRIPTS
from dancelm_tools.output_paths import (
    check_output_file,
    check_output_files,
    check_run_folder,
    temporary_name,
    write_via_temporary,
)

DEMO = os.path.join(REPO, "addon", "dancelm", "models", "demo.safetensors")


@pytest.fixture()
def layout(tmp_path):
    """A folder, a file, and a folder named like a BVH file."""
    (tmp_path / "afile").write_text("x")
    (tmp_path / "taken.bvh").mkdir()
    return tmp_path


def leftovers(folder):
    return [p for p in os.listdir(folder) if p.startswith(".dancelm-write-check")]


def test_a_writable_file_passes_and_the_probe_leaves_nothing(layout):
    check_output_file(layout / "out.bvh")
    check_output_file(layout / "afile")  # an existing file is replaced: fine
    check_output_files([layout / "a.bvh", layout / "a.v2.bvh"])
    assert leftovers(layout) == []


@pytest.mark.parametrize(
    "name,expected",
    [
        ("missing/out.bvh", "the folder '{root}/missing' does not exist"),
        ("afile/out.bvh", "'{root}/afile' is not a folder"),
        ("taken.bvh", "it is a folder, not a file name"),
        ("", "the file name is empty"),
    ],
)
def test_bad_files_are_refused_naming_the_path(layout, name, expected):
    path = str(layout / name) if name else ""
    with pytest.raises(ValueError) as e:
        check_output_file(path, "--out")
    assert expected.format(root=layout) in str(e.value)
    if name:
        assert f"'{path}'" in str(e.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="does not take new files"):
            check_output_file(ro / "out.bvh")
    finally:
        ro.chmod(0o700)


TEMPORARY_NAMES = [
    ("out.blend", "out.blend.part.blend"),  # Blender saves only names ending in .blend
    ("d/model.safetensors", "d/model.safetensors.part.safetensors"),
    ("a.b.c", "a.b.c.part.c"),
    ("notes", "notes.part"),
    ("dir.x/notes", "dir.x/notes.part"),  # a dot in a folder's name is no extension
    (".hidden", ".hidden.part"),  # nor is a leading dot
    (".hidden.json", ".hidden.json.part.json"),
    ("dot.", "dot..part."),
]


@pytest.mark.parametrize("final,temporary", TEMPORARY_NAMES)
def test_the_temporary_name_is_the_final_name_part_and_its_extension(final, temporary):
    assert temporary_name(final) == temporary


def test_the_native_writer_uses_the_same_temporary_name(tmp_path):
    clip = dn.Clip(30.0, [[0.0, 0.9, 0.0]] * 2, [[[0.0, 0.0, 0.0]] * 24] * 2)  # 2 rest frames
    for final, _ in TEMPORARY_NAMES:
        path = tmp_path / final
        path.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(temporary_name(path))  # a folder where the writer opens its temporary file
        with pytest.raises(ValueError) as e:
            dn.write_bvh(clip, str(path))
        assert f"cannot open '{temporary_name(path)}' for writing" in str(e.value), final
        assert not path.exists()


def test_write_via_temporary_renames_when_done_and_removes_after_a_failure(tmp_path):
    out = tmp_path / "out.json"
    with write_via_temporary(out) as tmp:
        assert tmp == temporary_name(out)
        with open(tmp, "w") as f:
            f.write("first")
        assert not out.exists()  # nothing under the final name until the file is complete
    assert out.read_text() == "first"
    with pytest.raises(RuntimeError, match="half way"):
        with write_via_temporary(out) as tmp:
            with open(tmp, "w") as f:
                f.write("half")
            raise RuntimeError("half way")
    assert out.read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_run_folders(layout):
    check_run_folder(layout)  # exists
    check_run_folder(layout / "new" / "deeper")  # can be made ...
    assert not (layout / "new").exists()  # ... and the check made nothing
    with pytest.raises(ValueError, match="it is a file, not a folder"):
        check_run_folder(layout / "afile")
    with pytest.raises(ValueError, match=f"'{layout}/afile' is a file, not a folder"):
        check_run_folder(layout / "afile" / "run")
    assert leftovers(layout) == []


def cli_run(cli, *args):
    t0 = time.perf_counter()
    p = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, timeout=60)
    return p, time.perf_counter() - t0


def test_cli_generate_refuses_every_variation_before_the_work(dancelm_cli, layout):
    # 64 x 100,000 frames would take hours: the refusal comes at once, before the model loads.
    p, seconds = cli_run(
        dancelm_cli,
        "generate",
        DEMO,
        "--frames",
        100000,
        "--variations",
        64,
        "--out",
        layout / "missing" / "out.bvh",
    )
    assert p.returncode == 2 and seconds < 5
    assert f"the folder '{layout}/missing' does not exist" in p.stderr
    # The second variation's name is a folder: named, the first one not written.
    (layout / "take.v2.bvh").mkdir()
    p, _ = cli_run(
        dancelm_cli, "generate", DEMO, "--frames", 100000, "--variations", 3, "--out",
        layout / "take.bvh",
    )  # fmt: skip
    assert p.returncode == 2 and f"'{layout}/take.v2.bvh': it is a folder" in p.stderr
    assert not (layout / "take.bvh").exists()


def test_cli_convert_refuses_its_output_before_reading(dancelm_cli, layout):
    # The input does not exist either: the output's error comes first.
    p, _ = cli_run(dancelm_cli, "convert", layout / "nothing.bvh", layout / "afile" / "out.bvh")
    assert p.returncode == 2 and f"'{layout}/afile' is not a folder" in p.stderr


def script(name, *args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SCRIPTS, os.environ.get("PYTHONPATH", "")]))
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, os.path.join(SCRIPTS, name), *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    return p, time.perf_counter() - t0


def test_train_refuses_its_run_folder_and_export_before_reading_the_corpus(layout):
    # No corpus at all: the output's error comes first.
    p, _ = script("train.py", "--corpus", layout / "nocorpus", "--out", layout / "afile" / "run")
    assert p.returncode == 2 and f"cannot make run folder '{layout}/afile/run'" in p.stderr
    p, _ = script(
        "train.py", "--corpus", layout / "nocorpus", "--out", layout / "run",
        "--export", layout / "missing" / "m.safetensors",
    )  # fmt: skip
    assert p.returncode == 2 and f"the folder '{layout}/missing' does not exist" in p.stderr
    assert not (layout / "run").exists()


def test_prepare_data_refuses_its_corpus_folder_before_reading(layout):
    p, _ = script("prepare_data.py", "--out", layout / "afile" / "corpus", "--bvh-dir", layout)
    assert p.returncode == 2 and f"cannot make corpus folder '{layout}/afile/corpus'" in p.stderr
