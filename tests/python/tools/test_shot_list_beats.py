"""The shot list's `beats` column (docs/FORMAT.md 6): none, scene, markers, a tempo
(BPM or BPM@FRAME) or a file of beat times, checked when the list is read, and the
generate.py flags each becomes (shot_run.music_flags, the add-on's Music box)."""

from __future__ import annotations

import pytest

from dancelm_tools.farm.shot_list import ShotListError, load_shot_list
from dancelm_tools.farm.shot_run import music_flags


def shots(tmp_path, beats_cells):
    (tmp_path / "a.blend").write_bytes(b"BLENDER-v304")
    (tmp_path / "song.beats.txt").write_text("0.5\n1.0\n1.5\n")
    rows = [f"s{k},a.blend,Armature,24,{cell}" for k, cell in enumerate(beats_cells)]
    path = tmp_path / "shots.csv"
    path.write_text("shot,blend,armature,frames,beats\n" + "\n".join(rows) + "\n")
    return load_shot_list(str(path))


def test_beats_cells_and_their_flags(tmp_path):
    got = shots(tmp_path, ["", "none", "scene", "Markers", "118", "118@12.5", "song.beats.txt"])
    assert [s.beats for s in got[:6]] == [
        "",
        "",
        "scene",
        "markers",
        "tempo 118 1",
        "tempo 118 12.5",
    ]
    assert got[6].beats == f"file {tmp_path / 'song.beats.txt'}"
    assert music_flags(got[0].beats) == []
    assert music_flags(got[2].beats) == [("--music-source", "SCENE")]
    assert music_flags(got[5].beats) == [
        ("--music-source", "TEMPO"),
        ("--music-bpm", "118"),
        ("--music-first-beat", "12.5"),
    ]
    assert music_flags(got[6].beats) == [
        ("--music-source", "FILE"),
        ("--music-beats-file", str(tmp_path / "song.beats.txt")),
    ]


def test_bad_beats_cells_are_reported_with_line_and_field(tmp_path):
    with pytest.raises(ShotListError) as e:
        shots(tmp_path, ["missing.txt", "0@3"])
    problems = e.value.problems
    assert any("line 2, field 'beats': 'missing.txt' is not none, scene" in p for p in problems)
    assert any("line 3, field 'beats': a tempo of more than 0" in p for p in problems)
