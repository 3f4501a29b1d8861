"""prepare_data.py on BVH manifests with categories: genre tokens from the category, the
category and take in the index, trimming, subsampling phases and mirroring of the train
split only, and the held-out takes kept out of training in every form."""

import json

import numpy as np
import pytest
from motion_fixtures import idle_ended_take
from prepare_data import main

import dancelm_native as dn
from dancelm_tools.corpus import Corpus, DataError
from dancelm_tools.prepare import prepare_corpus
from dancelm_tools.trimming import trim_range

# Self-made takes named like CMU's (subject_trial): file -> (dancer, genre, category).
TAKES = {
    "90_01.bvh": ("cmu90", "none", "walk"),
    "90_02.bvh": ("unknown", "none", "martial_arts"),
    "91_01.bvh": ("cmu91", "salsa", "dance"),
    "91_02.bvh": ("cmu91", "salsa", "dance"),
    "91_03.bvh": ("cmu91", "salsa", "dance"),
}


def write_takes(folder, manifest_name="takes_manifest.tsv", with_category=True):
    takes = folder / manifest_name.replace("_manifest.tsv", "")
    takes.mkdir(parents=True, exist_ok=True)
    for seed, name in enumerate(TAKES):
        if not (takes / name).exists():
            clip, _ = idle_ended_take(fps=120.0, dance_s=2.0 + 0.25 * seed, seed=seed)
            dn.write_bvh(clip, str(takes / name))
    header = "file\tdancer\tgenre" + ("\tcategory" if with_category else "")
    rows = [
        f"{n}\t{d}\t{g}" + (f"\t{c}" if with_category else "") for n, (d, g, c) in TAKES.items()
    ]
    manifest = folder / manifest_name
    manifest.write_text("\n".join([header] + rows) + "\n")
    return manifest


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    return write_takes(tmp_path_factory.mktemp("takes"))


@pytest.fixture(scope="module")
def augmented(manifest, tmp_path_factory):
    out = tmp_path_factory.mktemp("augmented")
    prepare_corpus(
        str(out),
        manifests=[str(manifest)],
        val_files=["91_02"],
        test_files=["91_03"],
        all_phases=True,
        mirror=True,
        progress=False,
        log=lambda s: None,
    )
    return Corpus(str(out))


def test_categories_become_genres_and_are_recorded(augmented):
    original = {
        c["take"]: c
        for c in augmented.clips
        if c["augmentation"] == {"phase": 0, "mirrored": False}
    }
    assert original["90_01"]["category"] == "walk"
    assert original["90_01"]["conditions"]["genre"] == "walk"
    assert original["90_02"]["conditions"]["genre"] == "martial_arts"
    assert original["90_02"]["conditions"]["dancer"] == "none"  # 'unknown' -> none
    assert original["91_01"]["category"] == "dance"
    assert original["91_01"]["conditions"]["genre"] == "salsa"  # dance keeps its style
    assert original["91_01"]["conditions"]["source"] == "takes"
    assert augmented.tokenizer.conditions["genre"] == ["none", "martial_arts", "salsa", "walk"]
    assert augmented.tokenizer.conditions["dancer"] == ["none", "cmu90", "cmu91"]
    by_category = augmented.index["frames_by_category"]
    assert set(by_category["train"]) == {"walk", "martial_arts", "dance"}
    assert by_category["val"]["dance"]["frames"] == original["91_02"]["frames"]
    assert augmented.index["version"] == 2


def test_a_manifest_without_categories_lists_dance(tmp_path):
    manifest = write_takes(tmp_path, "plain_manifest.tsv", with_category=False)
    index = prepare_corpus(
        str(tmp_path / "c"), manifests=[str(manifest)], progress=False, log=lambda s: None
    )
    assert {c["category"] for c in index["clips"]} == {"dance"}
    walk = next(c for c in index["clips"] if c["take"] == "90_01")
    assert walk["conditions"]["genre"] == "none"  # its genre column, as before


def test_takes_are_trimmed_unless_told_not_to(manifest, augmented, tmp_path):
    take = next(c for c in augmented.clips if c["name"] == "90_01")
    clip = dn.read_bvh(str(manifest.parent / "takes" / "90_01.bvh"))
    t = trim_range(clip)
    assert take["trim"] == t.as_index()
    assert (
        take["frames"]
        == dn.Clip(120.0, clip.trans[t.start : t.stop], clip.rotations[t.start : t.stop])
        .resample(30.0)
        .frames
    )
    assert take["trim"]["cut_pose_s"] > 0 and take["trim"]["cut_still_s"] > 1.0
    untrimmed = prepare_corpus(
        str(tmp_path / "c"),
        manifests=[str(manifest)],
        trim=False,
        progress=False,
        log=lambda s: None,
    )
    raw = next(c for c in untrimmed["clips"] if c["name"] == "90_01")
    assert raw["trim"] is None and raw["frames"] == clip.resample(30.0).frames > take["frames"]
    assert untrimmed["trim"]["enabled"] is False


def test_train_takes_come_in_every_phase_and_mirrored(manifest, augmented):
    copies = [c for c in augmented.clips if c["take"] == "91_01"]
    assert sorted(c["name"] for c in copies) == sorted(
        [
            "91_01",
            "91_01~m",
            "91_01~p1",
            "91_01~p1~m",
            "91_01~p2",
            "91_01~p2~m",
            "91_01~p3",
            "91_01~p3~m",
        ]
    )
    assert {c["split"] for c in copies} == {"train"}
    assert {(c["augmentation"]["phase"], c["augmentation"]["mirrored"]) for c in copies} == {
        (p, m) for p in range(4) for m in (False, True)
    }
    # Each copy's tokens are the native tokenizer's on the trimmed take resampled from its
    # phase's first input frame, mirrored by the native mirror_clip.
    clip = dn.read_bvh(str(manifest.parent / "takes" / "91_01.bvh"))
    t = trim_range(clip)
    trimmed = dn.Clip(clip.fps, clip.trans[t.start : t.stop], clip.rotations[t.start : t.stop])
    sequences = {}
    for c in copies:
        a = c["augmentation"]
        version = trimmed.resample(30.0, start=a["phase"] / clip.fps)
        if a["mirrored"]:
            version = dn.mirror_clip(version)
        expected = augmented.tokenizer.encode(version, c["conditions"])
        np.testing.assert_array_equal(augmented.sequence(c), expected)
        sequences[c["name"]] = augmented.sequence(c)
    # Four phases are four different frame sets; the mirror is a different dance.
    assert len({tuple(s) for s in sequences.values()}) == 8


def test_held_out_takes_are_never_augmented_nor_in_train(augmented):
    train_takes = {c["take"] for c in augmented.split("train")}
    for split, take in (("val", "91_02"), ("test", "91_03")):
        held = [c for c in augmented.clips if c["take"] == take]
        assert [c["split"] for c in held] == [split]
        assert (
            held[0]["augmentation"] == {"phase": 0, "mirrored": False} and held[0]["name"] == take
        )
        assert take not in train_takes
    # Every augmented copy is of a train take and is in train.
    copies = [c for c in augmented.clips if c["augmentation"] != {"phase": 0, "mirrored": False}]
    assert copies and all(c["split"] == "train" for c in copies)
    # The ranges are fitted on train only: the index says so and counts the copies.
    assert augmented.index["fit"]["clips"] == len(augmented.split("train"))


def test_another_file_of_a_held_out_take_may_not_train(manifest, tmp_path):
    # One take on two skeletons (like 05_20_cgspeed-mb and 05_20_cgspeed-daz).
    twins = tmp_path / "twins"
    twins.mkdir()
    for name in ("91_02.bvh", "91_02_other_skeleton.bvh"):
        (twins / name).write_bytes((manifest.parent / "takes" / "91_02.bvh").read_bytes())
    two = tmp_path / "twins_manifest.tsv"
    two.write_text(
        "file\tdancer\tgenre\n91_02.bvh\tcmu91\tsalsa\n91_02_other_skeleton.bvh\tcmu91\tsalsa\n"
    )
    with pytest.raises(
        DataError,
        match=r"91_02_other_skeleton\.bvh: CMU take 91_02 is in train, but "
        r"91_02\.bvh \(the same take\) is in val",
    ):
        prepare_corpus(
            str(tmp_path / "c"),
            manifests=[str(two)],
            val_files=["91_02.bvh"],
            progress=False,
            log=lambda s: None,
        )
    with pytest.raises(DataError, match="matches both --val-files and --test-files"):
        prepare_corpus(
            str(tmp_path / "c"),
            manifests=[str(two)],
            val_files=["91_02"],
            test_files=["91_02"],
            progress=False,
            log=lambda s: None,
        )


def test_command_line_flags(manifest, tmp_path, capsys):
    out = tmp_path / "c"
    assert (
        main(
            [
                "--out",
                str(out),
                "--bvh-manifest",
                str(manifest),
                "--val-files",
                "91_02",
                "--test-files",
                "91_03",
                "--mirror",
                "--no-trim",
                "--no-progress",
            ]
        )
        == 0
    )
    index = json.loads((out / "index.json").read_text())
    assert index["augmentation"] == {"all_phases": False, "mirror": True, "splits": ["train"]}
    assert index["trim"]["enabled"] is False and index["sources"]["test_files"] == ["91_03"]
    assert sorted(c["name"] for c in index["clips"] if c["take"] == "91_01") == ["91_01", "91_01~m"]
    log = capsys.readouterr().err
    assert "minutes by split and category" in log and "martial_arts" in log
    bad = tmp_path / "bad_manifest.tsv"
    bad.write_text("file\tdancer\tgenre\tcategory\n90_01.bvh\tcmu90\tnone\tflying\n")
    assert (
        main(
            [
                "--out",
                str(out),
                "--bvh-manifest",
                str(bad),
                "--bvh-dir",
                str(manifest.parent / "takes"),
            ]
        )
        == 2
    )
    assert "line 2: category 'flying'" in capsys.readouterr().err
    assert (
        main(["--out", str(out), "--bvh-manifest", str(manifest), "--trim-keep-still", "-1"]) == 2
    )
    assert "--trim-keep-still must be 0 or more seconds" in capsys.readouterr().err


def test_real_general_takes(shared_data, tmp_path):
    manifest = tmp_path / "general_manifest.tsv"
    lines = (shared_data / "cmu_general_manifest.tsv").read_text().splitlines()
    wanted = ("16_01.bvh", "07_01.bvh", "acrnn_martial_01.bvh", "94_04.bvh")
    manifest.write_text(
        "\n".join([lines[0]] + [row for row in lines[1:] if row.split("\t")[0] in wanted]) + "\n"
    )
    index = prepare_corpus(
        str(tmp_path / "c"),
        manifests=[str(manifest)],
        bvh_dir=str(shared_data / "cmu_general"),
        val_files=["94_04"],
        all_phases=True,
        mirror=True,
        progress=False,
        log=lambda s: None,
    )
    takes = {}
    for c in index["clips"]:
        takes.setdefault(c["take"], []).append(c)
    # 16_01 is written at 30 fps: one phase, and its mirror.
    assert len(takes["16_01"]) == 2 and takes["16_01"][0]["conditions"]["genre"] == "jump"
    assert len(takes["07_01"]) == 8 and takes["07_01"][0]["category"] == "walk"
    assert takes["acrnn_martial_01"][0]["conditions"]["dancer"] == "none"
    assert [c["split"] for c in takes["94_04"]] == ["val"]
    assert takes["94_04"][0]["conditions"]["genre"] == "indian"
    # 16_01 stands for seconds before and after its jump: trimmed to about 7 of 10.7 s.
    assert 6.0 < takes["16_01"][0]["frames"] / 30.0 < 8.0
