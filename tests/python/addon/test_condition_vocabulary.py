"""The conditioning vocabulary an animator reads: ids without spaces (krump, aist_d04, mBR1),
AIST++'s codes as aliases wherever a condition is typed (the native tokenizer, the CLI,
Model.generate, shot lists; the add-on's copy of the table tied to the native one), the
labels' "genres" of dancers and songs, and the warning for values never trained together."""

import json
import subprocess

import numpy as np
import pytest
from model_testing import spec_json, spread_model

import dancelm_native as dn
from dancelm.core import condition_words
from dancelm_tools import condition_labels
from dancelm_tools.model_file import write_model_file

CONDITIONS = {
    "genre": ["break", "krump", "salsa"],
    "dancer": ["aist_d04", "aist_d13", "cmu60"],
    "music": ["mBR1", "mKR3"],
}
SPEC = spec_json(CONDITIONS)
LABELS = {
    "genre": {"krump": {"label": "Krump"}, "break": {"label": "Break"}},
    "dancer": {
        "aist_d04": {"label": "AIST++ dancer 04 (Break)", "genres": ["break"]},
        "aist_d13": {"label": "AIST++ dancer 13 (Krump)", "genres": ["krump"]},
        "cmu60": {"label": "CMU subject 60 (salsa lead)"},  # no genres recorded: never warned
    },
    "music": {
        "mBR1": {"label": "AIST++ song mBR1 (Break, 90 BPM)", "genres": ["break"]},
        "mKR3": {"label": "AIST++ song mKR3 (Krump, 110 BPM)", "genres": ["krump"]},
    },
}
VOCABULARY = {g: ["none"] + v for g, v in CONDITIONS.items()} | {"source": ["none"]}


def test_the_add_on_alias_table_is_the_native_one():
    assert condition_words.ALIASES == dn.CONDITION_ALIASES
    assert dn.CONDITION_ALIASES["genre"]["gKR"] == "krump"
    assert dn.CONDITION_ALIASES["dancer"]["d04"] == "aist_d04"


@pytest.mark.parametrize(
    "group, typed, expected",
    [
        ("genre", "krump", "krump"),
        ("genre", "gKR", "krump"),
        ("genre", "gkr", "krump"),
        ("genre", "KRUMP", "krump"),
        ("genre", "gHO", "gHO"),  # house is not a value of this model: left for the error
        ("dancer", "d04", "aist_d04"),
        ("music", "mbr1", "mBR1"),
        ("music", "gKR", "gKR"),  # an alias of another group means nothing here
        ("source", "", ""),
    ],
)
def test_typed_values_resolve_alike_in_python_and_native(group, typed, expected):
    values = VOCABULARY[group]
    assert dn.resolve_condition_value(group, typed, values) == expected
    assert condition_words.resolve(group, typed, values) == expected


def test_the_tokenizer_takes_an_alias_for_its_value():
    tok = dn.Tokenizer(SPEC)
    krump = tok.condition_id("genre", "krump")
    assert tok.condition_id("genre", "gKR") == krump == tok.condition_id("genre", "Krump")
    assert tok.condition_id("dancer", "d13") == tok.condition_id("dancer", "aist_d13")
    assert list(tok.prefix({"genre": "gKR"})) == list(tok.prefix({"genre": "krump"}))
    with pytest.raises(
        ValueError, match=r"unknown genre 'gHO' \(valid: none, break, krump, salsa\)"
    ):
        tok.condition_id("genre", "gHO")


CASES = [
    (
        {"dancer": "aist_d04", "genre": "krump"},
        ["dancer aist_d04 is trained with genre break only, not krump"],
    ),
    ({"dancer": "d04", "genre": "gBR", "music": "mBR1"}, []),
    (
        {"dancer": "aist_d04", "music": "mKR3"},
        ["dancer aist_d04 (break) and music mKR3 (krump) never occur together"],
    ),
    (
        {"dancer": "d13", "genre": "break", "music": "mBR1"},
        [
            "dancer aist_d13 is trained with genre krump only, not break",
            "dancer aist_d13 (krump) and music mBR1 (break) never occur together",
        ],
    ),
    ({"dancer": "cmu60", "genre": "krump"}, []),
    ({"genre": "krump"}, []),
    (
        {"music": "mKR3", "genre": "salsa"},
        ["music mKR3 is trained with genre krump only, not salsa"],
    ),
]


@pytest.mark.parametrize("conditions, expected", CASES)
def test_combinations_never_trained_warn_alike_in_python_and_native(conditions, expected):
    assert dn.condition_combination_warnings(LABELS, VOCABULARY, conditions) == expected
    labels = condition_labels.check(LABELS, VOCABULARY)
    assert condition_words.combination_warnings(labels, VOCABULARY, conditions) == expected


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("vocabulary") / "aist.safetensors"
    write_model_file(
        str(path), spread_model("tiny", 3, SPEC), SPEC, {"kind": "test"}, conditioning_labels=LABELS
    )
    return path


def test_genres_travel_through_the_model_file(model_path):
    info = dn.Model.load(str(model_path)).info()
    assert info["conditioning_labels"]["dancer"]["aist_d04"]["genres"] == ["break"]
    assert "genres" not in info["conditioning_labels"]["dancer"]["cmu60"]
    assert "genres" not in info["conditioning_labels"]["genre"]["krump"]


@pytest.mark.parametrize(
    "labels, message",
    [
        ({"dancer": {"aist_d04": {"label": "x", "genres": ["house"]}}}, "'house' is not a genre"),
        ({"dancer": {"aist_d04": {"label": "x", "genres": "break"}}}, "must be a list of genre"),
        ({"genre": {"krump": {"label": "x", "genres": ["krump"]}}}, "only dancer and music"),
    ],
)
def test_bad_genres_are_refused_naming_the_field(labels, message):
    with pytest.raises(ValueError, match=message):
        condition_labels.check(labels, VOCABULARY)
    with pytest.raises(ValueError, match=r"conditioning_labels\.\w+\.\w+\.genres.*" + message[:8]):
        dn.condition_combination_warnings(labels, VOCABULARY, {})


def test_model_generate_takes_aliases(model_path):
    model = dn.Model.load(str(model_path))
    a = model.generate(frames=4, seed=5, conditions={"genre": "gKR", "dancer": "d13"})
    b = model.generate(frames=4, seed=5, conditions={"genre": "krump", "dancer": "aist_d13"})
    np.testing.assert_array_equal(np.asarray(a[0].rotations), np.asarray(b[0].rotations))


def test_cli_warns_about_a_combination_and_still_generates(dancelm_cli, model_path, tmp_path):
    out = tmp_path / "take.bvh"
    p = subprocess.run(
        [str(dancelm_cli), "generate", str(model_path), "--frames", "4", "--out", str(out),
         "--dancer", "d04", "--genre", "gKR", "--quiet"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "warning: dancer aist_d04 is trained with genre break only, not krump" in p.stderr
    assert out.exists()


def test_a_shot_list_takes_an_alias(model_path):
    from dancelm_tools.farm import shot_list

    problems = []
    shot_list._check_against_model(
        {"model": str(model_path), "genre": "gKR", "dancer": "d04", "music": "nope"},
        lambda field: field,
        problems,
    )
    assert problems == [
        f"music: unknown music 'nope' for model {model_path.name} (known: none, mBR1, mKR3)"
    ]


def test_the_labels_json_of_the_repository_still_checks():
    # The hand-written CMU words stay valid labels (corpus_labels merges them).
    with open(condition_labels.CMU_WORDS, encoding="utf-8") as f:
        words = json.load(f)
    vocabulary = {g: list(v) for g, v in words.items()}
    assert condition_labels.check(words, vocabulary)["genre"]["salsa"]["label"].startswith("Salsa")
