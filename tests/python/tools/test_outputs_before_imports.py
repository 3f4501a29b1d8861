"""train.py and prepare_data.py refuse an output they cannot write before the slow part
starts: when the error comes, torch, the corpus reader and the training (or the motion
readers and the preparation) have not even been imported. With a writable output the same
commands do import them, so what the assertions see is the order, not the environment."""

import json
import os
import subprocess
import sys

from dancelm_tools import SCRIPTS

WATCHED = (
    "torch",
    "dancelm_tools.training",
    "dancelm_tools.corpus",
    "dancelm_tools.prepare",
    "dancelm_tools.motion_readers",
)

RUN = """
import json, sys
import {command}
rc = {command}.main(sys.argv[1:])
print(json.dumps({{"rc": rc, "loaded": [m for m in {watched!r} if m in sys.modules]}}))
"""


def run(command, *args):
    """(exit code, the watched modules imported by then, stderr) of command.main(args)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SCRIPTS, os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run(
        [sys.executable, "-c", RUN.format(command=command, watched=WATCHED), *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert p.stdout, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    return out["rc"], out["loaded"], p.stderr


def test_train_refuses_its_outputs_before_importing_torch(tmp_path):
    (tmp_path / "afile").write_text("x")
    rc, loaded, err = run(
        "train",
        "--corpus",
        tmp_path / "no_corpus",
        "--out",
        tmp_path / "afile" / "run",
        "--steps",
        1,
    )
    assert rc == 2 and f"cannot make run folder '{tmp_path}/afile/run'" in err
    assert loaded == []
    rc, loaded, err = run(
        "train",
        "--corpus",
        tmp_path / "no_corpus",
        "--out",
        tmp_path / "run",
        "--export",
        tmp_path / "missing" / "m.safetensors",
        "--steps",
        1,
    )
    assert rc == 2 and f"the folder '{tmp_path}/missing' does not exist" in err
    assert loaded == []
    # Writable outputs: the run starts (torch, the trainer, the corpus reader) and fails
    # only at the missing corpus.
    rc, loaded, err = run(
        "train", "--corpus", tmp_path / "no_corpus", "--out", tmp_path / "run", "--steps", 1
    )
    assert rc == 2 and "no_corpus" in err
    assert {"torch", "dancelm_tools.training", "dancelm_tools.corpus"} <= set(loaded)


def test_prepare_data_refuses_its_corpus_folder_before_importing_the_readers(tmp_path):
    (tmp_path / "afile").write_text("x")
    rc, loaded, err = run(
        "prepare_data", "--out", tmp_path / "afile" / "corpus", "--bvh-dir", tmp_path
    )
    assert rc == 2 and f"cannot make corpus folder '{tmp_path}/afile/corpus'" in err
    assert loaded == []
    rc, loaded, err = run("prepare_data", "--out", tmp_path / "corpus", "--bvh-dir", tmp_path)
    assert rc == 2 and "no motion files found" in err
    assert {"dancelm_tools.prepare", "dancelm_tools.motion_readers"} <= set(loaded)
