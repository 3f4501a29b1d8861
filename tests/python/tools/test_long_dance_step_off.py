"""evaluate.py's long unprompted dance for a model with contact channels is made twice, with
the contact step and without it (the same seed), and plausibility reports both
("long", "long_contact_step_off"), so the step's share of the long dance's figures shows."""

from argparse import Namespace

import pytest

import dancelm_native as dn
from dancelm_tools.evaluation import long_dance_stats
from dancelm_tools.plausibility import FIGURE_KEYS, _long_case
from dancelm_tools.random_model import NEW_FORMAT, make_model


class OneClipCorpus:
    """What long_dance_stats reads of a corpus: its tokenizer and a split's sequences."""

    def __init__(self, model):
        self.tokenizer = model.tokenizer
        clip = model.generate(90, seed=1, feet_on_floor=False)[0]
        self.ids = self.tokenizer.encode(clip, {})

    def split(self, name):
        return [{"name": "take", "frames": 90, "conditions": {}}]

    def sequence(self, clip):
        return self.ids


@pytest.fixture(scope="module")
def contact_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("long") / "contact.safetensors"
    make_model("frame-tiny", 3, str(path), **NEW_FORMAT)
    return dn.Model.load(str(path))


def args(**kw):
    base = dict(long_seconds=2.0, seed=0, temperature=1.0, top_p=1.0, threads=1)
    return Namespace(**{**base, "no_plausibility": False, **kw})


def test_the_long_dance_is_made_with_and_without_the_contact_step(contact_model):
    corpus = OneClipCorpus(contact_model)
    out, on, off = long_dance_stats(contact_model, corpus, "val", args(), lambda s: None)
    assert on.frames == off.frames == 60 and out["long"]["seconds"] == 2.0
    alone = contact_model.generate(60, {}, seed=0, feet_on_floor=False)[0]
    assert (off.trans == alone.trans).all()  # the same dance, the step off
    assert not (on.trans == off.trans).all()  # the step moved the root
    tok = contact_model.tokenizer
    case = _long_case(tok, off, list(range(24)), {k: 1.0 for k in FIGURE_KEYS})
    assert set(case["overall"]) == set(FIGURE_KEYS) and len(case["thirds"]) == 3
    _, _, none = long_dance_stats(
        contact_model, corpus, "val", args(no_plausibility=True), lambda s: None
    )
    assert none is None  # no plausibility report: no second dance
