"""Genre steering (scripts/dancelm_tools/genre_steering.py): the classifier separates self-made
styles, scores real windows standing in for generated ones, and cross-validates on train."""

import numpy as np
import pytest
from corpus_fixtures import write_aist_folder

from dancelm_tools.corpus import Corpus
from dancelm_tools.genre_steering import real_windows, steering_report
from dancelm_tools.motion_stats import NearestCentroid, ShrinkageLDA, steering_features, take_of
from dancelm_tools.prepare import prepare_corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("steer")
    aist = write_aist_folder(root / "aist", seconds=8.0)  # genres break (1 Hz) and pop (2 Hz)
    prepare_corpus(
        str(root / "corpus"), aist=[str(aist)], bins=64, progress=False, log=lambda s: None
    )
    return Corpus(str(root / "corpus"))


def test_shrinkage_lda_uses_correlations_that_nearest_centroid_ignores():
    # The classes differ in feature 0 by less than its noise, and feature 1 measures that
    # noise: the difference of the two separates them, which LDA finds and nearest
    # centroid (centroids apart along feature 0 only) cannot.
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 2.0, 400)
    sign = np.repeat([1.0, -1.0], 200)
    x = np.stack([0.5 * sign + noise, noise + rng.normal(0, 0.05, 400)], axis=1)
    labels = ["a" if s > 0 else "b" for s in sign]
    fit, test = slice(0, 400, 2), slice(1, 400, 2)
    lda = ShrinkageLDA(0.05).fit(x[fit], labels[fit])
    nc = NearestCentroid().fit(x[fit], labels[fit])

    def acc(m):
        return np.mean(np.array(m.predict(x[test])) == np.array(labels[test]))

    assert acc(lda) > 0.95 and acc(nc) < 0.7, (acc(lda), acc(nc))
    assert ShrinkageLDA(1.0).fit(x, labels).predict(x) == nc.fit(x, labels).predict(x)


def test_steering_features_are_one_row_per_window(corpus):
    tok = corpus.tokenizer
    clip = tok.decode(corpus.sequence(corpus.split("train")[0]))  # 240 frames at 30 fps
    assert steering_features(clip, tok, 2.0).shape[0] == 4
    assert steering_features(clip, tok, 2.0, stride_seconds=1.0).shape[0] == 7
    assert steering_features(clip, tok, 2.0, start=0, stop=100).shape[0] == 1
    assert np.isfinite(steering_features(clip, tok, 2.0)).all()


def test_real_windows_standing_in_for_generated_ones_are_recognised(corpus):
    tok = corpus.tokenizer
    generated = {}
    for c in corpus.split("val"):
        generated.setdefault(c["conditions"]["genre"], []).append(tok.decode(corpus.sequence(c)))
    r = steering_report(corpus, "val", "genre", ["break", "pop"], generated, seconds=2.0)
    assert r["accuracy_on_generated"] == 1.0 and r["chance"] == 0.5
    assert r["per_value_accuracy_on_generated"] == {"break": 1.0, "pop": 1.0}
    assert r["accuracy_on_real_split"] == 1.0
    assert r["confusion"]["break"] == {"break": 4, "pop": 0}
    cv = r["cross_validation"]
    assert cv["blocked"]["balanced_accuracy"] == 1.0
    assert cv["by_take"]["takes"] == {"break": 3, "pop": 3}
    assert cv["by_take"]["balanced_accuracy"] == 1.0


def test_blocked_windows_never_overlap_the_held_out_block(corpus):
    tok = corpus.tokenizer
    clip = tok.decode(corpus.sequence(corpus.split("train")[0]))  # 240 frames
    inside, _ = real_windows(tok, [clip], ["break"], 2.0, None, (0, 2), inside=True)
    outside, _ = real_windows(tok, [clip], ["break"], 2.0, 1.0, (0, 2), inside=False)
    assert len(inside) == 2  # frames 0-119: two 60-frame windows
    assert len(outside) == 3  # frames 120-239, every 30 frames
    np.testing.assert_allclose(outside[0], steering_features(clip, tok, 2.0, start=120)[0])


def test_a_value_without_train_windows_is_a_clear_error(corpus):
    with pytest.raises(ValueError, match=r"no 2 s window of genre \['XX'\]"):
        steering_report(corpus, "val", "genre", ["break", "XX"], {}, seconds=2.0)


def test_takes_group_both_conversions_of_a_cmu_take():
    assert take_of({"name": "05_20_cgspeed-daz"}) == take_of({"name": "05_20_cgspeed-mb"})
    assert take_of({"name": "60_13_scaled#1"}) == "60_13"
    assert take_of({"name": "gBR_sBM_cAll_d04_mBR0_ch07#2"}) == "gBR_sBM_cAll_d04_mBR0_ch07"
