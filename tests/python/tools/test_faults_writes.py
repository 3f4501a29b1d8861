"""Faults that lose nothing: a process killed while it writes a BVH (`dancelm convert`), a
model file (scripts/dancelm_tools/model_file.py, `train.py --export`) or a corpus
(scripts/prepare_data.py), and a disk that is full.

Killed while writing: the kernel kills the writer at an exact byte. RLIMIT_FSIZE caps the
size of any file the child writes, and with SIGXFSZ at its default action the write that
crosses the cap kills the process, as `kill -9` would, with the file half written. The
previous file under the final name must be whole afterwards, and no half file may appear
under it. For the corpus (three files) the child is also killed at each rename.

Disk full: a 64-256 KB tmpfs mounted in a private mount namespace (`unshare -m`, or
`unshare -rm` for a user without root); the tests skip, saying so, where that is not
possible (/dev/full cannot stand in: every writer writes a temporary file beside its
target). The same write errors with EFBIG (RLIMIT_FSIZE with SIGXFSZ ignored) run
everywhere. The error must be clear, name the file, and leave the previous file as it was.
"""

import os
import resource
import shutil
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import BUILD_DIR, REPO_ROOT
from corpus_fixtures import write_aist_folder

import dancelm_native as dn
from dancelm_tools.corpus import DataError, load_corpus
from dancelm_tools.output_paths import temporary_name
from dancelm_tools.prepare import prepare_corpus

SCRIPTS = REPO_ROOT / "scripts"
# No .pyc writes in the children: a file-size limit must catch the write under test, not an
# import's cache file.
ENV = {
    **os.environ,
    "PYTHONPATH": f"{BUILD_DIR}:{SCRIPTS}:{REPO_ROOT / 'tests' / 'python'}",
    "PYTHONDONTWRITEBYTECODE": "1",
}


def killed_at(limit):
    """preexec_fn: the write that takes any file past `limit` bytes kills the process."""

    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)

    return set_limit


def refused_past(limit):
    """preexec_fn: writes past `limit` bytes fail with EFBIG ("File too large")."""

    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    return set_limit


def run_python(code, preexec_fn=None, args=()):
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *map(str, args)],
        env=ENV,
        capture_output=True,
        text=True,
        preexec_fn=preexec_fn,
        timeout=600,
    )


def unshare_prefix():
    return ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-rm"]


@pytest.fixture(scope="session")
def tiny_disk():
    """Runs a shell script with a tiny tmpfs mounted at $DISK in a private mount namespace
    (the mount is gone when the script ends, so the script checks what it needs)."""
    probe = subprocess.run(
        unshare_prefix() + ["sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
        text=True,
    )
    if probe.returncode != 0:
        pytest.skip(
            f"cannot mount a tiny tmpfs in a private mount namespace ({probe.stderr.strip()}): "
            f"the EFBIG tests cover the write errors"
        )

    def run(script, size_kb, directory, **env):
        wrapped = f'mount -t tmpfs -o size={size_kb}k tmpfs "$DISK" || exit 99\n' + textwrap.dedent(
            script
        )
        return subprocess.run(
            unshare_prefix() + ["sh", "-c", wrapped],
            env={**ENV, "DISK": str(directory), **env},
            capture_output=True,
            text=True,
            timeout=600,
        )

    return run


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


# --- BVH: dancelm convert ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def bvh_case(tmp_path_factory, dancelm_cli, shared_data_or_none):
    """(input take, the output it converts to, a different previous output)."""
    root = tmp_path_factory.mktemp("bvh")
    take = shared_data_or_none / "cmu" / "131_03.bvh" if shared_data_or_none else None
    if take is None or not take.is_file():  # a self-made SMPL take
        rng = np.random.default_rng(0)
        take = root / "take.bvh"
        dn.write_bvh(
            dn.Clip(30.0, rng.normal(size=(400, 3)), rng.normal(scale=0.4, size=(400, 24, 3))),
            str(take),
        )
    expected = root / "expected.bvh"
    subprocess.run([dancelm_cli, "convert", take, expected, "--fps", "30", "--quiet"], check=True)
    previous = root / "previous.bvh"
    dn.write_bvh(dn.Clip(30.0, np.zeros((3, 3)), np.zeros((3, 24, 3))), str(previous))
    return take, expected.read_bytes(), previous.read_bytes()


@pytest.fixture(scope="session")
def shared_data_or_none():
    from conftest import SHARED_DATA

    return SHARED_DATA if (SHARED_DATA / "cmu").is_dir() else None


@pytest.mark.parametrize("at", [1, 4096, "half"])
def test_convert_killed_while_writing_leaves_the_previous_bvh(tmp_path, dancelm_cli, bvh_case, at):
    take, expected, previous = bvh_case
    out = tmp_path / "out.bvh"
    out.write_bytes(previous)
    limit = len(expected) // 2 if at == "half" else at
    run = subprocess.run(
        [dancelm_cli, "convert", take, out, "--fps", "30", "--quiet"],
        preexec_fn=killed_at(limit),
        capture_output=True,
    )
    assert run.returncode == -signal.SIGXFSZ, (run.returncode, run.stderr)
    assert out.read_bytes() == previous  # whole, and nothing half-written under its name
    # The next run completes the job and tidies its temporary file.
    subprocess.run([dancelm_cli, "convert", take, out, "--fps", "30", "--quiet"], check=True)
    assert out.read_bytes() == expected
    assert listing(tmp_path) == ["out.bvh"]


def test_convert_write_error_names_the_file_and_keeps_the_previous_bvh(
    tmp_path, dancelm_cli, bvh_case
):
    take, expected, previous = bvh_case
    out = tmp_path / "out.bvh"
    out.write_bytes(previous)
    run = subprocess.run(
        [dancelm_cli, "convert", take, out, "--fps", "30"],
        preexec_fn=refused_past(4096),
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2, run.stderr
    assert (
        run.stderr.count("\n") == 1
        and f"{out}: cannot write '{temporary_name(out)}': File too large" in run.stderr
    )
    assert out.read_bytes() == previous
    assert listing(tmp_path) == ["out.bvh"]


def test_convert_on_a_full_disk_names_the_file_and_keeps_the_previous_bvh(
    tmp_path, dancelm_cli, bvh_case, tiny_disk
):
    take, expected, previous = bvh_case
    (tmp_path / "previous.bvh").write_bytes(previous)
    disk = tmp_path / "disk"
    disk.mkdir()
    run = tiny_disk(
        f'''
        cp "{tmp_path}/previous.bvh" "$DISK/out.bvh"
        "{dancelm_cli}" convert "{take}" "$DISK/out.bvh" --fps 30; echo "rc=$?"
        cmp -s "{tmp_path}/previous.bvh" "$DISK/out.bvh" && echo intact
        ls -A "$DISK"
    ''',
        64,
        disk,
    )
    assert "rc=2" in run.stdout, (run.stdout, run.stderr)
    out = f"{disk}/out.bvh"
    assert f"{out}: cannot write '{temporary_name(out)}': No space left on device" in run.stderr
    assert run.stderr.count("\n") == 1, run.stderr
    assert "intact" in run.stdout
    assert run.stdout.split("intact\n")[1].split() == ["out.bvh"]


# --- model files: scripts/dancelm_tools/model_file.py and train.py --export -----------------

# Python ignores SIGXFSZ from its start (write errors become EFBIG): a child that is to be
# killed at the limit puts the default action back itself.
WRITE_MODEL = """
    import signal, sys
    from dancelm_tools.random_model import make_model
    signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
    make_model("tiny", 1, sys.argv[1])
"""
WRITE_MODEL_REPORTING = """
    import sys
    from dancelm_tools.random_model import make_model
    from dancelm_tools.model_file import ModelWriteError
    try:
        make_model("tiny", 1, sys.argv[1])
    except ModelWriteError as e:
        print(e)
"""


@pytest.fixture(scope="module")
def previous_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "previous.safetensors"
    run = run_python(WRITE_MODEL.replace('"tiny", 1', '"tiny", 0'), args=[path])
    assert run.returncode == 0, run.stderr
    return path.read_bytes()


def model_loads(path):
    return dn.Model.load(str(path)).info()["config"]["n_layer"] == 2


@pytest.mark.parametrize("at", [1, 200_000])
def test_model_file_killed_while_writing_leaves_the_previous_file(tmp_path, previous_model, at):
    path = tmp_path / "model.safetensors"
    path.write_bytes(previous_model)
    run = run_python(WRITE_MODEL, preexec_fn=killed_at(at), args=[path])
    assert run.returncode == -signal.SIGXFSZ, (run.returncode, run.stderr[-2000:])
    assert path.read_bytes() == previous_model
    assert model_loads(path)
    # A kill leaves temporary files (ours, and the safetensors package's own .tmp*), never a
    # second file under a real name.
    ours = os.path.basename(temporary_name(path))
    assert [n for n in listing(tmp_path) if n not in (ours,) and not n.startswith(".tmp")] == [
        "model.safetensors"
    ]


def test_model_file_write_error_names_the_file(tmp_path, previous_model):
    path = tmp_path / "model.safetensors"
    path.write_bytes(previous_model)
    run = run_python(WRITE_MODEL_REPORTING, preexec_fn=refused_past(100_000), args=[path])
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith(f"{path}: cannot write the model file: "), run.stdout
    assert "File too large" in run.stdout, run.stdout
    assert path.read_bytes() == previous_model
    assert listing(tmp_path) == ["model.safetensors"]


@pytest.fixture(scope="module")
def small_corpus(tmp_path_factory):
    """(AIST++-style folder, a corpus made from it with 32 bins)."""
    root = tmp_path_factory.mktemp("corpus")
    aist = write_aist_folder(root / "aist", seconds=3.0)
    prepare_corpus(
        str(root / "corpus"), aist=[str(aist)], bins=32, progress=False, log=lambda s: None
    )
    return aist, root / "corpus"


EXPORT_KILLED = """
    import resource, signal, sys
    import train  # scripts/train.py, the command
    from dancelm_tools import training
    real_write = training.write_model_file

    def write_then_die(*args, **kwargs):  # the limit starts at the export, after the checkpoint
        limit = int(sys.argv[1])
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
        real_write(*args, **kwargs)

    training.write_model_file = write_then_die
    sys.exit(train.main(sys.argv[2:]))
"""


def train_args(corpus, run, export):
    return [
        "--corpus",
        corpus,
        "--out",
        run,
        "--config",
        "tiny",
        "--steps",
        "1",
        "--batch",
        "2",
        "--no-final-eval",
        "--no-progress",
        "--threads",
        "1",
        "--export",
        export,
    ]


def test_train_export_killed_while_writing_leaves_the_previous_model(
    tmp_path, small_corpus, previous_model
):
    _, corpus = small_corpus
    export = tmp_path / "export" / "model.safetensors"
    export.parent.mkdir()
    export.write_bytes(previous_model)
    run = run_python(EXPORT_KILLED, args=[100_000, *train_args(corpus, tmp_path / "run", export)])
    assert run.returncode == -signal.SIGXFSZ, (run.returncode, run.stderr[-2000:])
    assert export.read_bytes() == previous_model
    assert model_loads(export)


def test_model_file_on_a_full_disk_names_the_file(tmp_path, previous_model, tiny_disk):
    (tmp_path / "previous.safetensors").write_bytes(previous_model)
    disk = tmp_path / "disk"
    disk.mkdir()
    (tmp_path / "write.py").write_text(textwrap.dedent(WRITE_MODEL_REPORTING))
    run = tiny_disk(
        f'''
        cp "{tmp_path}/previous.safetensors" "$DISK/model.safetensors"
        "{sys.executable}" "{tmp_path}/write.py" "$DISK/model.safetensors"; echo "rc=$?"
        cmp -s "{tmp_path}/previous.safetensors" "$DISK/model.safetensors" && echo intact
        ls -A "$DISK"
    ''',
        len(previous_model) // 1024 + 64,
        disk,
    )
    assert "rc=0" in run.stdout, (run.stdout, run.stderr[-2000:])
    assert f"{disk}/model.safetensors: cannot write the model file: " in run.stdout, run.stdout
    assert "No space left on device" in run.stdout
    assert "intact" in run.stdout
    assert run.stdout.split("intact\n")[1].split() == ["model.safetensors"]


def test_train_reports_a_failed_export_in_one_line(tmp_path, monkeypatch, capsys):
    import train  # scripts/train.py, the command

    from dancelm_tools import training
    from dancelm_tools.model_file import ModelWriteError

    def export_fails(options):
        raise ModelWriteError(
            "/full/model.safetensors: cannot write the model file: No space left on device"
        )

    monkeypatch.setattr(training, "train", export_fails)  # train.py imports it once checked
    export = tmp_path / "model.safetensors"  # a folder that exists: the early output check passes
    assert train.main(["--corpus", "c", "--out", str(tmp_path / "o"), "--export", str(export)]) == 2
    assert (
        capsys.readouterr().err
        == "train: /full/model.safetensors: cannot write the model file: No space left on device\n"
    )


# --- corpora: scripts/prepare_data.py ---------------------------------------------------------

# A version-2 corpus: token ids, tokenizer, clip index, condition words, beats (FORMAT.md).
CORPUS_FILES = (
    "tokens.u16",
    "tokenizer.json",
    "index.json",
    "conditioning_labels.json",
    "beats.f32",
)

PREPARE_KILLED = """
    import os, resource, signal, sys
    from dancelm_tools.prepare import prepare_corpus
    aist, out = sys.argv[1], sys.argv[2]
    replace_to_die_at, byte_limit = int(sys.argv[3]), int(sys.argv[4])
    real_replace, calls = os.replace, []

    def replace_then_die(src, dst):  # dies just before its n-th rename
        calls.append(dst)
        if len(calls) == replace_to_die_at:
            os.kill(os.getpid(), signal.SIGKILL)
        real_replace(src, dst)

    os.replace = replace_then_die
    if byte_limit:
        resource.setrlimit(resource.RLIMIT_FSIZE, (byte_limit, byte_limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
    prepare_corpus(out, aist=[aist], bins=16, progress=False, log=lambda s: None)
"""


def corpus_state(folder):
    """What a reader of the corpus sees: its tokens and spec, or the error it gets."""
    try:
        corpus = load_corpus(str(folder))
    except DataError as e:
        return ("refused", str(e))
    return ("loaded", bytes(np.asarray(corpus.tokens)), corpus.spec_json, len(corpus.clips))


@pytest.mark.parametrize("kill", ["tokens half written", "rename 1", "rename 2", "rename 3"])
def test_prepare_killed_never_pairs_an_index_with_other_tokens(tmp_path, small_corpus, kill):
    aist, made = small_corpus
    out = tmp_path / "corpus"
    shutil.copytree(made, out)
    old = corpus_state(out)
    new_folder = tmp_path / "new"
    prepare_corpus(str(new_folder), aist=[str(aist)], bins=16, progress=False, log=lambda s: None)
    new = corpus_state(new_folder)
    # Same clips with other bins: the same number of tokens, so only the contents can tell
    # an old index from a new one.
    assert old[0] == new[0] == "loaded" and len(old[1]) == len(new[1]) and old[1] != new[1]

    tokens_bytes = len(new[1])
    at_rename, at_byte = (
        (0, tokens_bytes // 2) if kill == "tokens half written" else (int(kill[-1]), 0)
    )
    run = run_python(PREPARE_KILLED, args=[aist, out, at_rename, at_byte])
    assert run.returncode in (-signal.SIGKILL, -signal.SIGXFSZ), (
        run.returncode,
        run.stderr[-2000:],
    )
    state = corpus_state(out)
    if kill == "tokens half written":
        assert state == old  # killed while writing: the previous corpus, whole
    else:
        # Killed among the renames: the old corpus, the new one, or a folder that says it lacks
        # its index.
        assert state in (old, new) or (state[0] == "refused" and "index.json" in state[1]), state[
            :2
        ]
    # No file under a final name is half written.
    for name in ("tokens.u16", "tokenizer.json", "index.json"):
        if (out / name).exists():
            assert (out / name).read_bytes() in (
                (made / name).read_bytes(),
                (new_folder / name).read_bytes(),
            )
    # Preparing again repairs whatever the kill left.
    prepare_corpus(str(out), aist=[str(aist)], bins=16, progress=False, log=lambda s: None)
    assert corpus_state(out)[1:3] == new[1:3]


def test_prepare_on_a_full_disk_names_the_file_and_keeps_the_previous_corpus(
    tmp_path, small_corpus, tiny_disk
):
    aist, made = small_corpus
    size = sum(p.stat().st_size for p in made.iterdir())
    disk = tmp_path / "disk"
    disk.mkdir()
    run = tiny_disk(
        f'''
        cp -r "{made}" "$DISK/corpus"
        "{sys.executable}" "{SCRIPTS}/prepare_data.py" --out "$DISK/corpus" --aist "{aist}" \\
            --bins 16 --no-progress
        echo "rc=$?"
        for f in tokens.u16 tokenizer.json index.json conditioning_labels.json beats.f32; do
            cmp -s "{made}/$f" "$DISK/corpus/$f" && echo "intact $f"
        done
        ls -A "$DISK/corpus"
    ''',
        size // 1024 + 48,
        disk,
    )
    assert "rc=2" in run.stdout, (run.stdout, run.stderr[-2000:])
    assert (
        f"prepare_data: {disk}/corpus/tokens.u16: cannot write: No space left on device"
        in run.stderr
    ), run.stderr[-2000:]
    for name in CORPUS_FILES:
        assert f"intact {name}" in run.stdout
    assert sorted(run.stdout.split("intact beats.f32\n")[1].split()) == sorted(CORPUS_FILES)


def test_prepare_write_error_names_the_file(tmp_path, small_corpus):
    aist, made = small_corpus
    out = tmp_path / "corpus"
    shutil.copytree(made, out)
    run = subprocess.run(
        [
            sys.executable,
            SCRIPTS / "prepare_data.py",
            "--out",
            out,
            "--aist",
            aist,
            "--bins",
            "16",
            "--no-progress",
        ],
        env=ENV,
        capture_output=True,
        text=True,
        preexec_fn=refused_past(4096),
    )
    assert run.returncode == 2, run.stderr[-2000:]
    assert f"prepare_data: {out}/tokens.u16: cannot write: File too large" in run.stderr
    for name in CORPUS_FILES:
        assert (out / name).read_bytes() == (made / name).read_bytes()
    assert listing(out) == sorted(CORPUS_FILES)
