"""Runs scenario scripts (tests/blender/scenarios) in both Blenders the add-on supports:
Debian's Blender 3.4 executable (`blender --background`) and Blender 5.x as the bpy module
from PyPI (.venv-bpy). Each run gets its own user folders (BLENDER_USER_*), so installing
the add-on never touches the real Blender configuration.

Session fixtures build what the scenarios share: the add-on zip (scripts/package_addon.py
from the native build in $DANCELM_BUILD_DIR, default build/) and a tiny random model whose
tokenizer has genre and dancer values (scripts/make_model.py), and one whose file names
its conditioning values in words (labelled_model).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = Path(__file__).resolve().parent / "scenarios"
# The Blender loader: it runs each scenario, with the scenarios' folder, scripts/blender (the
# Blender helpers) and scripts/ (dancelm_tools) on sys.path.
LOADER = REPO / "scripts" / "blender" / "blender_addon.py"
BUILD_DIR = Path(os.environ.get("DANCELM_BUILD_DIR", REPO / "build"))
BPY_PYTHON = REPO / ".venv-bpy" / "bin" / "python"
TIMEOUT = 600


class Blender:
    def __init__(self, name: str):
        self.name = name

    def available(self) -> str:
        """'' when usable, else why not."""
        if self.name == "blender-3.4":
            return "" if shutil.which("blender") else "the blender executable is not installed"
        return "" if BPY_PYTHON.exists() else f"{BPY_PYTHON} is missing (bpy venv not set up)"

    def command(self, script: Path, *args: str) -> list:
        """The command line that runs a Python script inside this Blender."""
        if self.name == "blender-3.4":
            return [
                "blender",
                "--background",
                "--factory-startup",
                "--python-exit-code",
                "1",
                "--python",
                str(script),
                "--",
                *args,
            ]
        return [str(BPY_PYTHON), str(script), *args]

    def env(self, home: Path) -> dict:
        env = dict(os.environ)
        for var, sub in (
            ("BLENDER_USER_CONFIG", "config"),
            ("BLENDER_USER_SCRIPTS", "scripts"),
            ("BLENDER_USER_DATAFILES", "datafiles"),
            ("BLENDER_USER_RESOURCES", "resources"),
            ("BLENDER_USER_EXTENSIONS", "extensions"),
        ):
            env[var] = str(home / sub)
        env["DANCELM_BUILD_DIR"] = str(BUILD_DIR)
        env["OMP_NUM_THREADS"] = "1"
        env.pop("PYTHONPATH", None)
        # scripts/setup_env.sh puts .venv/bin first on PATH; Debian's Blender 3.4 (the system
        # Python, embedded) then finds that virtual environment (its pyvenv.cfg) and imports
        # its numpy 2, which Blender's audio module, built against numpy 1, cannot use. Run
        # Blender as an animator's shell would: without a virtual environment on PATH.
        env["PATH"] = os.pathsep.join(
            d
            for d in env.get("PATH", "").split(os.pathsep)
            if not os.path.isfile(os.path.join(os.path.dirname(d.rstrip("/")), "pyvenv.cfg"))
        )
        env.pop("VIRTUAL_ENV", None)
        return env

    def run(self, cmd: list, home: Path, timeout: int = TIMEOUT) -> subprocess.CompletedProcess:
        home.mkdir(parents=True, exist_ok=True)
        return subprocess.run(
            cmd, env=self.env(home), capture_output=True, text=True, timeout=timeout, cwd=str(home)
        )

    def scenario(self, name: str, args: dict, tmp_path: Path) -> dict:
        """Runs scenarios/NAME.py through the Blender loader with `args` (JSON); returns the
        JSON it reports."""
        result = tmp_path / f"{name}.{self.name}.json"
        args = dict(args, result=str(result))
        done = self.run(
            self.command(LOADER, str(SCENARIOS / f"{name}.py"), json.dumps(args)),
            tmp_path / f"home-{self.name}",
        )
        if done.returncode != 0 or not result.exists():
            pytest.fail(
                f"{name} in {self.name} exited {done.returncode}\n--- stdout\n{done.stdout[-4000:]}"
                f"\n--- stderr\n{done.stderr[-4000:]}"
            )
        return json.loads(result.read_text())

    def __repr__(self):
        return self.name


@pytest.fixture(params=["blender-3.4", "bpy-5"])
def blender(request) -> Blender:
    b = Blender(request.param)
    why = b.available()
    if why:
        pytest.skip(why)
    return b


@pytest.fixture(scope="session")
def native_library() -> Path:
    found = sorted(BUILD_DIR.glob("dancelm_native*.so"))
    if not found:
        pytest.skip(f"no native module in {BUILD_DIR} (build first, or set DANCELM_BUILD_DIR)")
    return found[0]


def _native_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = f"{BUILD_DIR}{os.pathsep}{REPO / 'scripts'}"
    return env


@pytest.fixture(scope="session")
def addon_zip(native_library, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("addon") / "dancelm-addon.zip"
    demo = REPO / "addon" / "dancelm" / "models" / "demo.safetensors"
    cmd = [
        sys.executable,
        str(REPO / "scripts" / "package_addon.py"),
        "--out",
        str(out),
        "--build-dir",
        str(BUILD_DIR),
    ] + ([] if demo.exists() else ["--no-model"])
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out


def _tiny_model(folder: Path, name: str, config: str = "tiny", *options: str) -> Path:
    """scripts/make_model.py's random model (seed 1) in `folder`, whose vocabulary has genres
    and dancers."""
    spec_file, model = folder / "spec.json", folder / name
    code = (
        "import json, sys, dancelm_native as d; s = json.loads(d.default_spec_json()); "
        "s['conditions'] = {'dancer': ['none', 'd01', 'd02'], "
        "'genre': ['none', 'salsa', 'hiphop'], "
        "'music': ['none'], 'source': ['none', 'cmu']}; open(sys.argv[1], 'w').write(json.dumps(s))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(spec_file)],
        env=_native_env(),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    done = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "make_model.py"),
            "--config",
            config,
            "--seed",
            "1",
            "--tokenizer",
            str(spec_file),
            "--out",
            str(model),
            *options,
        ],
        env=_native_env(),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return model


@pytest.fixture(scope="session")
def tiny_model(native_library, tmp_path_factory) -> Path:
    """A tiny random model (untrained, a flat GPT) whose vocabulary has genres and dancers."""
    return _tiny_model(tmp_path_factory.mktemp("model"), "tiny.safetensors")


@pytest.fixture(scope="session")
def beat_model(native_library, tmp_path_factory) -> Path:
    """A tiny random frame-level model with beat inputs, the same vocabulary as tiny_model."""
    return _tiny_model(
        tmp_path_factory.mktemp("beat-model"),
        "beats.safetensors",
        "frame-tiny",
        "--beat-inputs",
    )


@pytest.fixture(scope="session")
def contact_model(native_library, tmp_path_factory) -> Path:
    """A tiny random frame model of the new format: contact channels (and a contact head),
    heights above the floor."""
    model = tmp_path_factory.mktemp("contact_model") / "contact.safetensors"
    done = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "make_model.py"),
            "--config",
            "frame-tiny",
            "--new-format",
            "--seed",
            "2",
            "--out",
            str(model),
        ],
        env=_native_env(),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return model


# Display names for the labelled model's conditioning values (some values left without one).
CONDITIONING_LABELS = {
    "genre": {
        "salsa": {
            "label": "Salsa (CMU subjects 60/61)",
            "description": "Couple dance from the CMU takes",
        },
        "walk": {"label": "Walk"},
        "modern": {"label": "Modern dance"},
    },
    "dancer": {
        "cmu60": {"label": "CMU subject 60", "description": "Salsa, leading", "genres": ["salsa"]}
    },
}
# Its left elbow's channels span only this (radians), so keys can leave the model's range.
NARROW_ELBOW = 0.3


@pytest.fixture(scope="session")
def labelled_model(native_library, tmp_path_factory) -> Path:
    """A tiny random model whose file names its conditioning values in words
    (CONDITIONING_LABELS) and whose left elbow's channels span only +-NARROW_ELBOW."""
    model = tmp_path_factory.mktemp("labelled") / "labelled.safetensors"
    code = (
        "import json, sys, torch, dancelm_native as d\n"
        "from dancelm_tools.model import GPT, config_for\n"
        "from dancelm_tools.model_file import write_model_file\n"
        "s = json.loads(d.default_spec_json())\n"
        "s['conditions'] = {'dancer': ['none', 'cmu60', 'cmu61'], "
        "'genre': ['none', 'salsa', 'walk', 'modern'],\n"
        "                   'music': ['none'], 'source': ['none', 'cmu']}\n"
        "for c in s['channels']:\n"
        "    if c['name'].startswith('left_elbow.'):\n"
        "        c['lo'], c['hi'] = -float(sys.argv[3]), float(sys.argv[3])\n"
        "spec = json.dumps(s)\n"
        "torch.manual_seed(2)\n"
        "m = GPT(config_for('tiny', d.Tokenizer(spec).vocab_size))\n"
        "write_model_file(sys.argv[1], m, spec, {'kind': 'test', 'steps': 0}, "
        "conditioning_labels=json.loads(sys.argv[2]))\n"
    )
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            str(model),
            json.dumps(CONDITIONING_LABELS),
            str(NARROW_ELBOW),
        ],
        env=_native_env(),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return model


@pytest.fixture(scope="session")
def extension_zip(native_library, tmp_path_factory) -> Path:
    """The zip with the native wheel, for Blender 4.2+ extensions. The wheel comes from
    $DANCELM_WHEEL or dist/wheels (scripts/package_addon.py --build-wheel builds it there)."""
    wheels = (
        [Path(os.environ["DANCELM_WHEEL"])]
        if os.environ.get("DANCELM_WHEEL")
        else sorted(
            (REPO / "dist" / "wheels").glob("dancelm_native-*.whl"), key=lambda p: p.stat().st_mtime
        )
    )
    if not wheels or not wheels[-1].exists():
        pytest.skip(
            "no dancelm_native wheel (build one: scripts/package_addon.py --build-wheel, "
            "or set DANCELM_WHEEL)"
        )
    out = tmp_path_factory.mktemp("extension") / "dancelm-extension.zip"
    done = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "package_addon.py"),
            "--out",
            str(out),
            "--build-dir",
            str(BUILD_DIR),
            "--no-model",
            "--wheel",
            str(wheels[-1]),
        ],
        capture_output=True,
        text=True,
    )
    if "older than the native sources" in done.stderr:
        pytest.skip(
            f"the wheel {wheels[-1]} is older than the native sources (rebuild it: "
            "scripts/package_addon.py --build-wheel)"
        )
    assert done.returncode == 0, done.stderr
    return out
