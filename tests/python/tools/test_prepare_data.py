"""Data preparation: corpus layout, splits, conditions, tokens from the native tokenizer,
ranges fitted on train only, and clear errors for bad inputs."""

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest
from corpus_fixtures import (
    AIST_IGNORED,
    AIST_TRAIN,
    AIST_VAL,
    write_aist_folder,
    write_amass_folder,
)

import dancelm_native as dn
from dancelm_tools.corpus import Corpus, DataError
from dancelm_tools.motion_readers import read_aist_pickle, read_amass_npz
from dancelm_tools.prepare import prepare_corpus


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    root = tmp_path_factory.mktemp("sources")
    return write_aist_folder(root / "aist", seconds=4.0), write_amass_folder(root / "amass")


@pytest.fixture(scope="module")
def corpus_dir(sources, tmp_path_factory):
    aist, amass = sources
    out = tmp_path_factory.mktemp("corpus")
    prepare_corpus(
        str(out),
        aist=[str(aist)],
        amass=[str(amass)],
        progress=False,
        max_frames=100,
        log=lambda s: None,
    )
    return out


def test_corpus_index_splits_and_conditions(corpus_dir):
    corpus = Corpus(str(corpus_dir))
    by_name = {c["name"].split("#")[0]: c for c in corpus.clips}
    for name in AIST_TRAIN:
        assert by_name[name]["split"] == "train"
    for name in AIST_VAL:
        assert by_name[name]["split"] == "val"
    assert AIST_IGNORED not in by_name
    assert by_name["gBR_sBM_cAll_d04_mBR1_ch01"]["conditions"] == {
        "dancer": "aist_d04",
        "genre": "break",
        "music": "mBR1",
        "source": "aist",
    }
    # AMASS: HuMoR splits by sub-dataset; 3 s at 30 fps = 90 frames.
    assert by_name["01_01_poses"]["split"] == "train"
    assert by_name["0005_Walking001_poses"]["split"] == "val"
    assert by_name["Box_1_poses"]["split"] == "test"
    assert by_name["01_01_poses"]["conditions"]["source"] == "amass"
    assert by_name["01_01_poses"]["frames"] == 90
    reasons = {e["file"].rsplit("/", 1)[-1]: e["reason"] for e in corpus.index["skipped"]}
    assert reasons[f"{AIST_IGNORED}.pkl"] == "AIST++ ignore list"
    assert "shape file" in reasons["shape.npz"]
    assert reasons["short_poses.npz"].startswith("shorter than 1 s")
    assert corpus.tokenizer.conditions["genre"] == ["none", "break", "pop"]


def test_long_clips_are_cut_into_parts(corpus_dir):
    corpus = Corpus(str(corpus_dir))
    parts = [c for c in corpus.clips if c["name"].startswith("gBR_sBM_cAll_d04_mBR1_ch01")]
    # 4 s at 30 fps = 120 frames, max 100 -> two parts of 60.
    assert [c["frames"] for c in parts] == [60, 60]
    assert [c["part"] for c in parts] == [0, 1]


def test_tokens_are_the_native_tokenizers(corpus_dir, sources):
    aist, _ = sources
    corpus = Corpus(str(corpus_dir))
    assert corpus.tokens.dtype == np.dtype("<u2")
    assert isinstance(corpus.tokens, np.memmap)
    clip = read_aist_pickle(aist / "gPO_sBM_cAll_d10_mPO1_ch08.pkl").resample(30.0)
    entry = next(c for c in corpus.clips if c["name"] == "gPO_sBM_cAll_d10_mPO1_ch08#0")
    expected = corpus.tokenizer.encode(clip.slice(0, 60), entry["conditions"])
    np.testing.assert_array_equal(corpus.sequence(entry), expected)
    assert entry["quantization"]["mean_abs_error_deg"] < 0.5


def test_ranges_are_fitted_on_train_only(corpus_dir, sources):
    aist, amass = sources
    corpus = Corpus(str(corpus_dir))
    train = [read_aist_pickle(aist / f"{n}.pkl").resample(30.0) for n in AIST_TRAIN]
    train.append(read_amass_npz(amass / "CMU/01/01_01_poses.npz").resample(30.0))
    spec = json.loads(corpus.spec_json)
    fitted = json.loads(dn.fit_spec(json.dumps(spec), train, 0.1))
    assert spec["channels"] == fitted["channels"]
    with_val = train + [read_aist_pickle(aist / f"{n}.pkl").resample(30.0) for n in AIST_VAL]
    other = json.loads(dn.fit_spec(json.dumps(spec), with_val, 0.1))
    assert other["channels"] != spec["channels"]


def test_corrupt_pickle_strict_names_the_file_and_lenient_skips(tmp_path):
    aist = write_aist_folder(tmp_path / "aist", seconds=2.0)
    bad = aist / f"{AIST_TRAIN[1]}.pkl"
    bad.write_bytes(bad.read_bytes()[:300])
    with pytest.raises(DataError, match=rf"{AIST_TRAIN[1]}\.pkl: not a readable pickle"):
        prepare_corpus(
            str(tmp_path / "c1"), aist=[str(aist)], strict=True, progress=False, log=lambda s: None
        )
    index = prepare_corpus(
        str(tmp_path / "c2"), aist=[str(aist)], progress=False, log=lambda s: None
    )
    skipped = {e["file"].rsplit("/", 1)[-1]: e["reason"] for e in index["skipped"]}
    assert skipped[bad.name].startswith("unreadable:")


def test_malicious_pickle_in_a_folder_runs_nothing(tmp_path):
    aist = write_aist_folder(tmp_path / "aist", seconds=2.0)
    marker = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            import os

            return (os.system, (f"touch {marker}",))

    with open(aist / f"{AIST_TRAIN[2]}.pkl", "wb") as f:
        pickle.dump({"smpl_poses": Evil(), "smpl_trans": np.zeros((2, 3))}, f)
    index = prepare_corpus(
        str(tmp_path / "c"), aist=[str(aist)], progress=False, log=lambda s: None
    )
    assert not marker.exists()
    assert any("refused" in e["reason"] for e in index["skipped"])


def test_npz_without_poses_is_skipped_with_the_reason(tmp_path):
    amass = write_amass_folder(tmp_path / "amass")
    np.savez(
        amass / "CMU" / "01" / "01_02_poses.npz",
        trans=np.zeros((50, 3)),
        mocap_framerate=np.array(120.0),
    )
    index = prepare_corpus(
        str(tmp_path / "c"), amass=[str(amass)], progress=False, log=lambda s: None
    )
    reasons = {e["file"].rsplit("/", 1)[-1]: e["reason"] for e in index["skipped"]}
    assert "missing field 'poses'" in reasons["01_02_poses.npz"]
    with pytest.raises(DataError, match=r"01_02_poses\.npz: missing field 'poses'"):
        prepare_corpus(
            str(tmp_path / "c2"),
            amass=[str(amass)],
            strict=True,
            progress=False,
            log=lambda s: None,
        )


def test_manifest_naming_a_missing_file(tmp_path, repo_root, build_dir):
    (tmp_path / "takes").mkdir()
    manifest = tmp_path / "takes_manifest.tsv"
    manifest.write_text("file\tdancer\tgenre\nnot_there.bvh\tx\tsalsa\n")
    with pytest.raises(DataError, match=r"line 2: names 'not_there\.bvh', which is not a file"):
        prepare_corpus(
            str(tmp_path / "c"), manifests=[str(manifest)], progress=False, log=lambda s: None
        )
    # The command line says the same in one line, exit code 2.
    r = subprocess.run(
        [
            sys.executable,
            str(repo_root / "scripts" / "prepare_data.py"),
            "--out",
            str(tmp_path / "c"),
            "--bvh-manifest",
            str(manifest),
        ],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )
    assert r.returncode == 2
    assert "not_there.bvh" in r.stderr and "Traceback" not in r.stderr


def test_manifest_missing_columns(tmp_path):
    manifest = tmp_path / "m.tsv"
    manifest.write_text("file\tstyle\na.bvh\tsalsa\n")
    with pytest.raises(DataError, match=r"lacks column\(s\) \['dancer', 'genre'\]"):
        prepare_corpus(
            str(tmp_path / "c"), manifests=[str(manifest)], progress=False, log=lambda s: None
        )


def test_real_bvh_with_fps_override_and_val_files(tmp_path, shared_data):
    manifest = tmp_path / "cmu_manifest.tsv"
    manifest.write_text(
        "file\tdancer\tgenre\tfps\n"
        "131_01.bvh\tcmu131\tmj_style\t\n"
        "131_02.bvh\tcmu131\tmj_style\t60\n"
        "05_pirouette_daz.bvh\tcmu5\tmodern\t\n"
    )
    index = prepare_corpus(
        str(tmp_path / "c"),
        manifests=[str(manifest)],
        bvh_dir=str(shared_data / "cmu"),
        val_files=["05_pirouette"],
        trim=False,
        progress=False,
        log=lambda s: None,
    )
    clips = {c["name"]: c for c in index["clips"]}
    # Untrimmed: 994 frames at 120 fps -> 249 at 30; 1247 frames said to be 60 fps -> 624 at 30.
    assert clips["131_01"]["frames"] == 249
    assert clips["131_02"]["frames"] == 624
    assert clips["05_pirouette_daz"]["split"] == "val"
    assert clips["131_01"]["conditions"] == {
        "dancer": "cmu131",
        "genre": "mj_style",
        "music": "none",
        "source": "cmu",
    }
    corpus = Corpus(str(tmp_path / "c"))
    clip = dn.read_bvh(str(shared_data / "cmu" / "131_01.bvh"))
    expected = corpus.tokenizer.encode(clip.resample(30.0), clips["131_01"]["conditions"])
    np.testing.assert_array_equal(corpus.sequence(clips["131_01"]), expected)
