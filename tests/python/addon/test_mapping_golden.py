"""Every rig family the presets knew before the mapping engine is detected as it was then: the
engine's detect() against tests/fixtures/mapping_golden.json (written by the presets of that
time; see mapping_golden_rigs.py). Same preset, bones, chains, chain modes, places, settings,
follows, root motion, missing joints, alternatives and notes; the engine's confidence and
reason per joint are new and left out of the comparison."""

import json

import mapping_golden_rigs as rigs
import pytest

from dancelm.core import mapping


def _without_new_keys(detected: dict) -> dict:
    for entry in detected["map"]["joints"].values():
        entry.pop("confidence", None)
        entry.pop("reason", None)
    return detected


@pytest.fixture(scope="module")
def golden(fixtures_dir):
    return json.loads((fixtures_dir / "mapping_golden.json").read_text())


def test_the_golden_file_covers_every_rig(golden):
    assert set(golden) == set(rigs.RIGS)


@pytest.mark.parametrize("rig", sorted(rigs.RIGS))
def test_preset_rig_detected_as_before(golden, rig):
    got = _without_new_keys(rigs.detection(mapping.detect, mapping.to_dict, rigs.RIGS[rig]))
    assert json.loads(json.dumps(got)) == golden[rig]


def test_named_presets_resolve_as_detected(golden):
    # A preset named by the animator gives the same bones as the one detected.
    for rig in ("mixamo", "daz_genesis", "rigify_generated"):
        preset = golden[rig]["map"]["preset"]
        named = mapping.mapping_for(rigs.RIGS[rig], preset)
        assert {j: e["bone"] for j, e in golden[rig]["map"]["joints"].items()} == named.bones
