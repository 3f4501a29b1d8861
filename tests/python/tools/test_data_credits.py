"""The credits of the training data: one text per source, carried by the model file and the
add-on (its CREDITS.txt and the Model sub-panel)."""

import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from dancelm_tools.data_credits import credits_for  # noqa: E402
from dancelm_tools.model_file import read_metadata  # noqa: E402

BUNDLED = os.path.join(ROOT, "addon", "dancelm", "models", "demo.safetensors")


def test_each_source_gets_its_credit_once():
    both = credits_for(["aistpp", "cmu", "cmu_general", "aist"])
    assert len(both) == 2
    assert "AIST Dance Video Database" in both[0] and "CC BY 4.0" in both[0]
    assert "mocap.cs.cmu.edu" in both[1]
    assert credits_for(["cmu_general"]) == [both[1]]
    assert credits_for(["CMU_SomeAmassSubset"]) == []  # no credit invented for unknown data


def test_the_addon_zip_credits_what_the_bundled_model_was_trained_on():
    prov = read_metadata(BUNDLED)["provenance"]
    credits = prov["data_credits"]
    with open(os.path.join(ROOT, "addon", "dancelm", "CREDITS.txt"), encoding="utf-8") as f:
        text = f.read()
    assert credits, "the bundled model was trained on data that asks for credit"
    for credit in credits:
        assert credit in text
    assert json.dumps(credits)  # plain strings, as the Model sub-panel shows them
