"""Training under torchrun trains like one process: two gloo processes on this machine's CPUs
follow the one-process run step for step (bits/frame and gradient norm of the global batch),
and a checkpoint written under either number of processes resumes under the other. Each
torchrun start costs three torch imports, so the two architectures share the cases: the frame
model runs 20 steps from scratch under two processes and hands over to one, the flat GPT
resumes a one-process checkpoint under two."""

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
import torch
from corpus_fixtures import AIST_TRAIN, write_aist_folder
from train import parse_args

from dancelm_tools.distributed import World
from dancelm_tools.prepare import prepare_corpus
from dancelm_tools.training import train

# Tiny models, one thread per process, no dropout (its masks are each process's own). The
# windows (32 frames, the GPT's 30) are longer than some clips, so the processes' shards hold
# different frame counts: normalising each process's loss by its own frames would show.
# No all-conditions dropout for the frame model either: its windows (every condition and the
# beats dropped) make this tiny run amplify float rounding, so that one process on 2 threads
# drifts from one on 1 thread by 2e-3 (bits/frame) and 5e-2 (gradient norm) by step 30;
# without them 1e-5 and 6e-4. The draws themselves are the global batch's on every process
# (one seeded sampler; each process keeps its rows), as without it.
CONFIGS = {
    "frame": ["--config", "frame-tiny", "--set", "n_embd=32", "--all-dropout", "0"],
    "gpt": ["--config", "tiny", "--set", "n_embd=32", "--set", "n_layer=1", "--block-size", "450"],
}
CLIP_SECONDS = [0.5, 0.7, 1.0, 1.6, 2.4, 3.0]  # at 30 frames/s: 15 to 90 frames


@pytest.fixture(scope="module")
def corpus_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("dist")
    aist = write_aist_folder(root / "aist", seconds=3.0, fps=60.0)
    for name, seconds in zip(AIST_TRAIN, CLIP_SECONDS):
        path = aist / f"{name}.pkl"
        with open(path, "rb") as f:
            take = pickle.load(f)
        frames = int(seconds * 60.0)
        take["smpl_poses"], take["smpl_trans"] = (
            take["smpl_poses"][:frames],
            take["smpl_trans"][:frames],
        )
        with open(path, "wb") as f:
            pickle.dump(take, f)
    prepare_corpus(
        str(root / "corpus"),
        aist=[str(aist)],
        bins=16,
        joints=["pelvis", "left_knee", "right_knee"],  # 13 channels a frame
        min_seconds=0.4,
        trim=False,
        progress=False,
        log=lambda s: None,
    )
    return root / "corpus"


def options(corpus_dir, out, arch, *extra):
    return [
        "--corpus",
        str(corpus_dir),
        "--out",
        str(out),
        *CONFIGS[arch],
        "--batch",
        "6",  # 3 windows a process: the shards are not the one-process batch
        "--lr",
        "3e-3",
        "--dropout",
        "0",
        "--pretrain-fraction",
        "0.5",  # both phases, both samplers
        "--log-every",
        "1",
        "--val-every",
        "1000",
        "--ckpt-every",
        "1000",
        "--no-final-eval",
        "--threads",
        "1",
        "--no-progress",
        *extra,
    ]


def one_process(corpus_dir, out, arch, *extra):
    train(parse_args(options(corpus_dir, out, arch, *extra)))


def two_processes(corpus_dir, out, arch, repo_root, build_dir, *extra):
    """scripts/train.py under torchrun, two gloo processes on the CPU. A process left waiting
    for the other is killed at the time limit."""
    env = {
        "PATH": os.environ.get("PATH", ""),
        "PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}",
        "OMP_NUM_THREADS": "1",
    }
    command = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        str(repo_root / "scripts" / "train.py"),
        *options(corpus_dir, out, arch, *extra),
    ]
    p = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # the launcher and its workers, to end together
    )
    try:
        stdout, stderr = p.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail("the two processes did not finish in 300 s (one waiting for the other?)")
    assert p.returncode == 0, stderr[-3000:]
    results = [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
    # One clock, rank 0's (which a time budget, the schedule of a run without --steps and the
    # stop follow): both processes end at the same step with the same elapsed time.
    assert len(results) == 2, stdout
    assert results[0]["steps"] == results[1]["steps"]
    assert results[0]["elapsed_s"] == results[1]["elapsed_s"] > 0


def steps_of(run):
    """{step: (train bits/frame, gradient norm)} of a run folder's checkpoint history."""
    state = torch.load(run / "checkpoint.pt", weights_only=False)
    train_records = [h for h in state["history"] if "grad_norm" in h]
    return {h["step"]: (h["train_bpf"], h["grad_norm"]) for h in train_records}


def assert_same_steps(got, want, steps, rtol):
    """The same (bits/frame, gradient norm) at every step, within rtol (one for each)."""
    assert sorted(got) == list(steps), sorted(got)
    a = np.array([got[s] for s in steps])
    b = np.array([want[s] for s in steps])
    np.testing.assert_allclose(a[:, 0], b[:, 0], rtol=rtol[0], atol=0)
    np.testing.assert_allclose(a[:, 1], b[:, 1], rtol=rtol[1], atol=0)


def assert_same_weights(run, reference, relative=None):
    """Every weight within 1e-5 of the reference's; or, with `relative`, the distance of all
    the weights together within that fraction of their norm."""
    a = torch.load(reference / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(run / "checkpoint.pt", weights_only=False)["model"]
    if relative is not None:
        distance = sum(((b[k] - t).double() ** 2).sum() for k, t in a.items()).sqrt()
        norm = sum((t.double() ** 2).sum() for t in a.values()).sqrt()
        assert distance / norm < relative, float(distance / norm)
        return
    for name, t in a.items():
        torch.testing.assert_close(b[name], t, atol=1e-5, rtol=1e-4)


def test_two_frame_model_processes_train_like_one_and_hand_over_to_one(
    corpus_dir, tmp_path, repo_root, build_dir
):
    # Measured: two processes stay within 1e-5 (bits/frame) and 6e-4 (gradient norm) of one
    # over the 30 steps, float32 sums in another order drifting through AdamW; each process
    # normalising by its own frames is off by 2e-2 and 0.24. The weights at step 30: 1.4e-5 of
    # their norm apart (one process on 2 threads against 1 thread: 3e-5, single weights up to
    # 8e-5, the embeddings of rarely drawn conditions), where steps 21-30 move them 1.7e-2.
    rtol = (1e-4, 2e-3)
    # The one-process reference: 30 steps, interrupted after 20 and resumed.
    one = tmp_path / "one"
    one_process(corpus_dir, one, "frame", "--steps", "30", "--stop-after", "20")
    one_process(corpus_dir, one, "frame", "--steps", "30", "--resume")
    want = steps_of(one)
    assert sorted(want) == list(range(1, 31))
    assert len({round(v[0], 3) for v in want.values()}) > 20  # the losses move

    # Two processes from scratch follow it for 20 steps and write the checkpoint ...
    two = tmp_path / "two"
    extra = ("--steps", "30", "--stop-after", "20")
    two_processes(corpus_dir, two, "frame", repo_root, build_dir, *extra)
    assert_same_steps(steps_of(two), want, range(1, 21), rtol)
    assert "2 process(es), global batch 6 windows" in (two / "train.log").read_text()

    # ... which one process resumes with the same next steps and weights.
    one_process(corpus_dir, two, "frame", "--steps", "30", "--resume")
    assert_same_steps(steps_of(two), want, range(1, 31), rtol)
    assert_same_weights(two, one, relative=1e-4)


def test_two_flat_gpt_processes_resume_a_one_process_run(
    corpus_dir, tmp_path, repo_root, build_dir
):
    # The flat GPT's loss is normalised by tokens, not frames: the same rule, its own code.
    # Measured: within 2e-7 of one process; each normalising by its own tokens: 3e-3
    # (gradient norm), since the two clips shorter than its window are rarely drawn.
    one = tmp_path / "one"
    one_process(corpus_dir, one, "gpt", "--steps", "20", "--stop-after", "10")
    handed = tmp_path / "handed"
    shutil.copytree(one, handed)  # the one-process checkpoint at step 10
    one_process(corpus_dir, one, "gpt", "--steps", "20", "--resume")
    want = steps_of(one)
    assert len({round(v[0], 3) for v in want.values()}) > 10

    two_processes(corpus_dir, handed, "gpt", repo_root, build_dir, "--steps", "20", "--resume")
    assert_same_steps(steps_of(handed), want, range(1, 21), (1e-5, 1e-5))
    assert_same_weights(handed, one)


def test_the_global_batch_is_shared_among_the_processes():
    parts = [World(rank, 3).rows(8) for rank in range(3)]
    assert [(p.start, p.stop) for p in parts] == [(0, 2), (2, 5), (5, 8)]
    assert World().rows(1) == slice(0, 1)
    with pytest.raises(ValueError, match="--batch 2 is the global batch, shared by 3"):
        World(0, 3).rows(2)
