"""AIST++ through its manifest: the reader (labels from the columns, not the file name), the
official pickle against the manifest's npz, the val guard, the beats of each take (kinematic
beats against the manifest's tempo) and what the corpus records: self-made takes in
tests/fixtures' tiny manifest, and the real ../shared/data where present."""

import csv
import json
import re
import shutil

import numpy as np
import pytest
from aist_fixtures import FIRST_BEAT_S, beat_take, write_npz, write_tiny_aistpp

import dancelm_native as dn
from dancelm_tools import kinematic_beats as kb
from dancelm_tools.corpus import DataError, load_corpus
from dancelm_tools.motion_readers import read_aist_pickle, read_amass_npz
from dancelm_tools.prepare import aist_manifest_items, prepare_corpus


@pytest.fixture
def tiny(tmp_path):
    return write_tiny_aistpp(tmp_path)


def prepare(tmp_path, manifest, **kw):
    kw.setdefault("progress", False)
    kw.setdefault("log", lambda s: None)
    return prepare_corpus(str(tmp_path / "corpus"), aist_manifests=[str(manifest)], **kw)


# ------------------------------------------------------------------------------ the reader


def test_manifest_labels_come_from_its_columns_not_the_file_name(tiny):
    items = {i.take: i for i in aist_manifest_items(str(tiny))}
    # synth_b.npz's name says nothing: genre, dancer, music and tempo are the columns'.
    b = items["synth_b"]
    assert b.conditions == {
        "dancer": "aist_d13",
        "genre": "krump",
        "music": "mKR3",
        "source": "aistpp",
    }
    assert (b.bpm, b.split, b.category, b.frames) == (110.0, "train", "dance", 330)
    assert b.words["genre"]["krump"]["label"] == "Krump"
    assert b.words["dancer"]["aist_d13"]["label"] == "AIST++ dancer 13 (Krump)"
    assert b.words["music"]["mKR3"]["label"] == "AIST++ song mKR3 (Krump, 110 BPM)"
    assert items["synth_c"].split == "val"


@pytest.mark.parametrize(
    "column, value, message",
    [
        ("genre", "gXX", "line 2: AIST++ genre code 'gXX'"),
        ("dancer", "d99", "line 2: AIST++ dancer 'd99'"),
        ("bpm", "fast", "line 2: bpm 'fast' is not a number"),
        ("split", "later", "line 2: split 'later'"),
        ("file", "missing.npz", "names 'missing.npz', which is not a file"),
    ],
)
def test_a_bad_manifest_row_names_the_line_and_the_field(tiny, column, value, message):
    with open(tiny, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    rows[0][column] = value
    with open(tiny, "w", encoding="utf-8", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), delimiter="\t")
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(DataError, match=re.escape(message)):
        aist_manifest_items(str(tiny))


def test_a_manifest_without_the_tempo_column_is_refused(tmp_path):
    bad = tmp_path / "aistpp_manifest.tsv"
    bad.write_text("file\tgenre\tdancer\nx.npz\tgBR\td01\n")
    with pytest.raises(DataError, match=r"lacks column\(s\) \['genre_name', 'music', 'bpm'"):
        aist_manifest_items(str(bad))


# ------------------------------------------------------------------------------ the corpus


def test_corpus_of_the_tiny_manifest(tmp_path, tiny):
    index = prepare(tmp_path, tiny, mirror=True)
    corpus = load_corpus(str(tmp_path / "corpus"))
    by_name = {c["name"]: c for c in corpus.clips}
    # Mirroring for the train split only: the val take is there once, as it is.
    assert sorted(by_name) == sorted(
        ["synth_a", "synth_a~m", "synth_b", "synth_b~m", "synth_c", "synth_d", "synth_d~m"]
    )
    val = corpus.split("val")
    assert [c["take"] for c in val] == ["synth_c"]
    assert val[0]["augmentation"] == {"phase": 0, "mirrored": False}
    # Every train value is in the vocabulary; the val take's dancer d05 only through val.
    conditions = json.loads(corpus.spec_json)["conditions"]
    assert {"break", "krump", "house"} <= set(conditions["genre"])
    assert "aist_d04" in conditions["dancer"] and "mKR3" in conditions["music"]
    # Minutes per genre, dancer and source, original and with the mirrored copies.
    minutes = index["frames_by_condition"]
    assert minutes["genre"]["train"]["krump"]["original_frames"] == by_name["synth_b"]["frames"]
    assert minutes["genre"]["train"]["krump"]["frames"] == 2 * by_name["synth_b"]["frames"]
    assert minutes["dancer"]["val"]["aist_d05"]["frames"] == by_name["synth_c"]["frames"]
    assert set(minutes["source"]["train"]) == {"aistpp"}
    # Beats beside the tokens: the beat takes fit, the beatless one is no beat.
    assert index["beats"]["takes_with_tempo"] == 4
    assert index["beats"]["no_beat_takes"] == ["synth_d"]
    for name, clip in by_name.items():
        beats = corpus.beats(clip)
        assert beats.shape == (clip["frames"], 2) and beats.dtype == np.float32
        first = FIRST_BEAT_S[clip["take"]]
        if first is None:
            assert (beats == 0).all() and clip["beat"]["has_beat"] is False
            continue
        bpm = float(beats[0, 0])
        assert np.all(beats[:, 0] == bpm) and 0 <= beats[:, 1].min() and beats[:, 1].max() < 1
        # The phase is 0 on the known beats (the clip's frames in its take's time).
        t = clip["start_s"] + np.arange(clip["frames"]) / corpus.index["fps"]
        expected = ((t - first) * bpm / 60) % 1
        gap = np.abs((beats[:, 1] - expected + 0.5) % 1 - 0.5)
        assert gap.max() < 0.02, name
    # The labels file: words for the animator, and each dancer's and song's one genre.
    labels = json.loads((tmp_path / "corpus" / "conditioning_labels.json").read_text())
    assert labels["genre"]["krump"]["label"] == "Krump"
    assert labels["dancer"]["aist_d04"] == {
        "label": "AIST++ dancer 04 (Break)",
        "description": "AIST Dance Video Database dancer d04, who dances Break",
        "genres": ["break"],
    }
    assert labels["music"]["mHO1"]["genres"] == ["house"]
    assert labels["source"]["aistpp"]["label"] == "AIST++"


def test_beats_of_an_older_or_damaged_corpus(tmp_path, tiny):
    prepare(tmp_path, tiny)
    folder = tmp_path / "corpus"
    index = json.loads((folder / "index.json").read_text())
    del index["beats_file"]  # a version 1 corpus: no beats at all
    (folder / "index.json").write_text(json.dumps(index))
    old = load_corpus(str(folder))
    assert all((old.beats(c) == 0).all() for c in old.clips)
    index["beats_file"] = "beats.f32"
    (folder / "index.json").write_text(json.dumps(index))
    (folder / "beats.f32").write_bytes((folder / "beats.f32").read_bytes()[:-8])
    with pytest.raises(DataError, match=r"beats\.f32: \d+ bytes, the index's \d+ frames need"):
        load_corpus(str(folder))


def test_a_held_out_take_in_train_under_another_source_is_refused(tmp_path, tiny):
    # The same takes listed again with synth_c in train: val takes are never trained on.
    other = tmp_path / "more" / "aistpp_manifest.tsv"
    other.parent.mkdir()
    shutil.copytree(tmp_path / "aistpp", other.parent / "aistpp")
    other.write_text(tiny.read_text().replace("ch03\t300\t30\tval", "ch03\t300\t30\ttrain"))
    with pytest.raises(DataError, match=r"AIST\+\+ take synth_c is in train, but .* is in val"):
        prepare_corpus(
            str(tmp_path / "corpus"),
            aist_manifests=[str(tiny), str(other)],
            progress=False,
            log=lambda s: None,
        )


def test_val_files_hold_out_manifest_takes_too(tmp_path, tiny):
    index = prepare(tmp_path, tiny, mirror=True, val_files=["synth_a"])
    assert {c["name"] for c in index["clips"] if c["split"] == "val"} == {"synth_a", "synth_c"}


def test_a_file_whose_frames_disagree_with_the_manifest_is_skipped(tmp_path, tiny):
    poses, trans = beat_take(100, 30, 90, 0.2)
    write_npz(tmp_path / "aistpp" / "synth_a.npz", poses, trans)
    index = prepare(tmp_path, tiny)
    assert any(
        "synth_a.npz: 100 frames, its manifest says 300" in s["reason"] for s in index["skipped"]
    )
    with pytest.raises(DataError, match="100 frames, its manifest says 300"):
        prepare(tmp_path, tiny, strict=True)


# ------------------------------------------------------------------------------ the beats


def test_the_phase_of_a_known_grid_is_found():
    fps = 30.0
    for bpm, first in ((80, 0.6), (90, 0.2), (117.5, 0.33), (135, 0.05)):
        poses, trans = beat_take(360, fps, bpm, first, seed=3)
        clip = read_clip(poses, trans, fps)
        beats = kb.take_beats(clip.joint_positions(), fps, bpm)
        period = 60 / bpm
        error = ((beats.first_beat_s - first) / period + 0.5) % 1 - 0.5
        assert abs(error) < 0.02, (bpm, first, beats)
        assert beats.has_beat and beats.fit > kb.FIT_THRESHOLD


def test_beats_at_a_wrong_tempo_do_not_fit():
    poses, trans = beat_take(600, 30.0, 100, 0.2, seed=4)
    positions = read_clip(poses, trans, 30.0).joint_positions()
    assert kb.take_beats(positions, 30.0, 100).has_beat
    # 1.25x and 0.8x are in no simple ratio to the grid (3/4, 1, 4/3 are excluded from the null).
    for wrong in (125.0, 80.0 * 1.1):
        assert not kb.take_beats(positions, 30.0, wrong).has_beat


def test_frame_beats_lay_the_grid_on_a_clip():
    beats = kb.TakeBeats(120.0, 0.25, 9.0, 0.8, 20, True)
    rows = kb.frame_beats(beats, start_s=1.0, frames=4, fps=4.0)
    # Frames at 1.0, 1.25, 1.5, 1.75 s; beats every 0.5 s from 0.25 s.
    np.testing.assert_allclose(rows[:, 1], [0.5, 0.0, 0.5, 0.0], atol=1e-6)
    assert (rows[:, 0] == 120).all()
    assert (kb.frame_beats(None, 0.0, 3, 30.0) == 0).all()
    no_fit = kb.TakeBeats(120.0, 0.25, 1.0, 0.3, 20, False)
    assert (kb.frame_beats(no_fit, 0.0, 3, 30.0) == 0).all()


def read_clip(poses, trans, fps):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = f"{d}/take.npz"
        write_npz(path, poses, trans, fps)
        return read_amass_npz(path)


# ------------------------------------------------------------------------------ real data


@pytest.fixture(scope="module")
def aistpp(shared_data):
    if not (shared_data / "aistpp_manifest.tsv").exists():
        pytest.skip(f"the AIST++ takes are not in {shared_data} (aistpp_manifest.tsv)")
    return shared_data


def test_official_pickle_and_manifest_npz_hold_the_same_motion(aistpp):
    pkl = read_aist_pickle(aistpp / "aist" / "gBR_sBM_cAll_d04_mBR1_ch01.pkl")
    npz = read_amass_npz(aistpp / "aistpp" / "gBR_sBM_cAll_d04_mBR1_ch01.npz")
    assert (pkl.fps, npz.fps) == (60.0, 30.0)
    even = np.arange(0, pkl.frames, 2)
    assert npz.frames == len(even)
    np.testing.assert_allclose(np.asarray(npz.trans), np.asarray(pkl.trans)[even], atol=1e-5)
    np.testing.assert_allclose(
        np.asarray(npz.joint_positions()), np.asarray(pkl.joint_positions())[even], atol=1e-5
    )


def test_real_manifest_reads_every_take(aistpp):
    items = aist_manifest_items(str(aistpp / "aistpp_manifest.tsv"))
    assert len(items) == 1143
    assert sum(i.split == "val" for i in items) == 20
    genres = {i.conditions["genre"] for i in items}
    assert genres == {
        "break", "house", "ballet_jazz", "street_jazz", "krump",
        "la_hiphop", "lock", "middle_hiphop", "pop", "waack",
    }  # fmt: skip
    # Each dancer and each song belongs to one genre.
    for group in ("dancer", "music"):
        pairs = {(i.conditions[group], i.conditions["genre"]) for i in items}
        assert len(pairs) == len({v for v, _ in pairs})


def test_real_takes_beats_agree_between_the_halves_of_a_take(aistpp):
    """The phase fitted on each half of a basic-routine take that fits predicts the other's:
    the grid is the motion's, not the estimator's (32 of 33 sBM takes agree within 0.15 beat,
    9 of 14 freestyle sFM takes, on every 5th of the first 200 of each)."""
    rows = list(csv.DictReader(open(aistpp / "aistpp_manifest.tsv"), delimiter="\t"))
    fitted = agreed = 0
    for row in [r for r in rows if r["situation"] == "sBM"][:200:10]:
        clip = read_amass_npz(aistpp / "aistpp" / row["file"])
        p, bpm, half = clip.joint_positions(), float(row["bpm"]), clip.frames // 2
        whole = kb.take_beats(p, clip.fps, bpm)
        if not whole.has_beat:
            continue
        fitted += 1
        first = kb.take_beats(p[:half], clip.fps, bpm)
        second = kb.take_beats(p[half:], clip.fps, bpm)
        shift = (second.first_beat_s + half / clip.fps - first.first_beat_s) * bpm / 60
        agreed += abs((shift + 0.5) % 1 - 0.5) < 0.15
    assert fitted >= 8
    assert agreed >= 0.8 * fitted


def test_dancelm_native_knows_the_npz_reader(aistpp):
    # The AMASS reader turns Z up into the Clip's Y up: the pelvis stands above the floor.
    clip = read_amass_npz(aistpp / "aistpp" / "gKR_sBM_cAll_d28_mKR1_ch01.npz")
    p = np.asarray(clip.joint_positions())
    head, foot = dn.smpl_joint_names().index("head"), dn.smpl_joint_names().index("left_ankle")
    assert np.median(p[:, head, 1] - p[:, foot, 1]) > 1.0
