"""scripts/demo_prompt.py: the demo's prompt take, its genre in the model's words and its
beat, on a real AIST++ validation take (skipped without ../shared/data)."""

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import pytest

import dancelm_native as dn

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

import demo_prompt  # noqa: E402

SHARED = os.path.join(os.path.dirname(ROOT), "shared", "data")
TAKE = os.path.join(SHARED, "aistpp", "gLO_sFM_cAll_d14_mLO0_ch08.npz")
BUNDLED = os.path.join(ROOT, "addon", "dancelm", "models", "demo.safetensors")


def model_with_genres(genres):
    return SimpleNamespace(tokenizer=SimpleNamespace(conditions={"genre": ["none", *genres]}))


def test_the_takes_genre_code_becomes_the_models_value():
    assert demo_prompt.model_genre(model_with_genres(["break", "lock"]), "gLO") == "lock"
    # A model without the take's genre gets its first real genre, never "none".
    assert demo_prompt.model_genre(model_with_genres(["salsa", "walk"]), "gLO") == "salsa"
    assert demo_prompt.model_genre(model_with_genres([]), "gLO") == "none"


@pytest.mark.skipif(not os.path.exists(TAKE), reason=f"no AIST++ take at {TAKE}")
def test_an_aist_take_becomes_a_bvh_prompt_with_its_tempo_and_first_beat(tmp_path):
    bvh = tmp_path / "prompt.bvh"
    run = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "demo_prompt.py"), BUNDLED, TAKE]
        + ["--bvh-out", str(bvh), "--start", "4"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["bvh"] == str(bvh) and out["bpm"] == 80.0  # the manifest's tempo
    # The first beat at or after the prompt's first frame: within one beat (22.5 frames).
    assert 1.0 <= out["first_beat_frame"] < 1.0 + 30 * 60 / 80
    written = dn.read_bvh(str(bvh))
    assert written.frames == 1439 and abs(written.fps - 30.0) < 1e-9


def test_a_missing_take_is_an_error_that_names_it(tmp_path):
    missing = str(tmp_path / "nope.npz")
    run = subprocess.run(
        [sys.executable, os.path.join(ROOT, "scripts", "demo_prompt.py"), BUNDLED, missing]
        + ["--bvh-out", str(tmp_path / "p.bvh")],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert run.returncode == 2 and missing in run.stderr
