"""dancelm's Python tooling as one package: data preparation, the PyTorch models, training,
evaluation, model files, the farm runtime (farm/: shot lists, shot runs, the batch),
packaging and benchmarks. The commands in scripts/ (prepare_data.py, train.py, evaluate.py,
...) are thin: they parse their arguments and call into these modules. Importing the package
itself needs only the standard library, and so does farm/ (scripts/batch.py runs on a farm
worker's own python3); the modules that need numpy, torch or dancelm_native import them
themselves. Installed into .venv in editable mode (scripts/pyproject.toml).
"""

import os

SCRIPTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPO = os.path.dirname(SCRIPTS)


def build_dir() -> str:
    """The CMake build folder holding dancelm_native: $DANCELM_BUILD_DIR, default build/."""
    return os.environ.get("DANCELM_BUILD_DIR", os.path.join(REPO, "build"))
