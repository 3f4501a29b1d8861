"""The preview that generate.py renders (addon/dancelm/preview.py): a headless render of a
few frames around the end of the prompt, measured in the PNGs. The body (its own colour,
apart from the ground's and the sky's) is at least half the picture's height with all of it
in view, and the label at the top left tells a prompt frame from a generated one; the
contact sheet tiles frames of the continuation only."""

import re

import numpy as np
from conftest import REPO
from PIL import Image

GENERATE = REPO / "scripts" / "generate.py"  # the old path, which runs scripts/blender/generate.py
WIDTH, HEIGHT = 160, 120


def _batch_command(blender, scene, *args):
    if blender.name == "blender-3.4":
        return ["blender", "--background", str(scene), "--python", str(GENERATE), "--", *args]
    return blender.command(GENERATE, "--scene", str(scene), *args)


def pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int32)


def body_mask(rgb: np.ndarray) -> np.ndarray:
    """The body's pixels: its orange-brown is the only colour with red well above blue (the
    ground and the sky are grey, the labels blue and green)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r - b > 40) & (r > g + 8)


def label_colour(rgb: np.ndarray, rows: int, columns: int) -> str:
    """'blue', 'green' or 'none': the colour of most label-coloured pixels in the top-left
    rows x columns, the label's corner."""
    corner = rgb[:rows, :columns]
    r, g, b = corner[..., 0], corner[..., 1], corner[..., 2]
    blue = np.mean((b > r + 60) & (b > g + 40))
    green = np.mean((g > r + 40) & (g > b + 30))
    if max(blue, green) < 0.3:
        return "none"
    return "blue" if blue > green else "green"


def test_preview_frames_body_height_and_labels(blender, addon_zip, tiny_model, tmp_path):
    scene = tmp_path / "scene.blend"
    blender.scenario(
        "make_scene", {"zip": str(addon_zip), "blend": str(scene), "fps": 30}, tmp_path
    )
    frames_dir, sheet = tmp_path / "frames", tmp_path / "sheet.png"
    frames_dir.mkdir()
    done = blender.run(
        _batch_command(
            blender,
            scene,
            "--armature",
            "Armature",
            "--frames",
            "6",
            "--controlled",
            "left_shoulder,left_elbow",
            "--seed",
            "1",
            "--model",
            str(tiny_model),
            "--threads",
            "1",
            "--out",
            str(tmp_path / "out.blend"),
            "--render-frames",
            str(frames_dir),
            "--render-from",
            "22",
            "--render-size",
            f"{WIDTH}x{HEIGHT}",
            "--contact-sheet",
            str(sheet),
            "--contact-sheet-grid",
            "3x2",
        ),
        tmp_path / f"home-{blender.name}",
    )
    assert done.returncode == 0, done.stderr[-3000:]
    # The prompt is frames 1-24 of the scene, the continuation 25-30.
    written = sorted(p.name for p in frames_dir.iterdir())
    assert written == [f"frame_{f:05d}.png" for f in range(22, 31)], written
    label_rows, label_columns = HEIGHT // 8, WIDTH // 3

    for frame in (22, 24):  # prompt frames: the rig stands, arms out (make_scene)
        rgb = pixels(frames_dir / f"frame_{frame:05d}.png")
        assert rgb.shape == (HEIGHT, WIDTH, 3)
        rows = np.nonzero(body_mask(rgb).any(axis=1))[0]
        columns = np.nonzero(body_mask(rgb).any(axis=0))[0]
        assert len(rows), f"no body in frame {frame}"
        height = rows[-1] - rows[0] + 1
        # Half the picture is the requirement for any pose; standing, the body fills about
        # two thirds (preview.VIEW_HEIGHT_PER_RIG_HEIGHT), so a camera drifting back fails here.
        assert height >= 0.6 * HEIGHT, (frame, height)
        # The whole body is in view: it touches no edge of the picture.
        assert rows[0] > 0 and rows[-1] < HEIGHT - 1, (frame, rows[0], rows[-1])
        assert columns[0] > 0 and columns[-1] < WIDTH - 1, (frame, columns[0], columns[-1])
        assert label_colour(rgb, label_rows, label_columns) == "blue", frame

    prompt, generated = (
        pixels(frames_dir / "frame_00024.png"),
        pixels(frames_dir / "frame_00025.png"),
    )
    corner = np.abs(
        prompt[:label_rows, :label_columns] - generated[:label_rows, :label_columns]
    ).sum(axis=2)
    assert np.mean(corner > 100) > 0.3, (
        "the label region should differ between prompt and generated frames"
    )
    for frame in range(25, 31):
        assert (
            label_colour(pixels(frames_dir / f"frame_{frame:05d}.png"), label_rows, label_columns)
            == "green"
        )

    # The contact sheet: 3x2 tiles with a 6-pixel margin and padding, frames of the
    # continuation only (labelled as generated), spread from its first to its last frame.
    line = next(line for line in done.stdout.splitlines() if str(sheet) in line)
    assert re.search(r"frames 25, .*, 30\)", line), line
    tiles = pixels(sheet)
    assert tiles.shape == (2 * HEIGHT + 3 * 6, 3 * WIDTH + 4 * 6, 3)
    for row in range(2):
        for column in range(3):
            top, left = 6 + row * (HEIGHT + 6), 6 + column * (WIDTH + 6)
            tile = tiles[top : top + HEIGHT, left : left + WIDTH]
            assert label_colour(tile, label_rows, label_columns) == "green", (row, column)


def test_contact_sheet_bad_arguments(blender, tmp_path):
    """Rejected while the arguments are read, before any scene is needed."""
    home = tmp_path / f"home-{blender.name}"
    out = str(tmp_path / "o.blend")
    cases = {
        "grid without tiles": (
            ["--contact-sheet", str(tmp_path / "s.png"), "--contact-sheet-grid", "0x3"],
            "expected 1 to 100 tiles",
        ),
        "not a png": (
            ["--contact-sheet", str(tmp_path / "s.jpg")],
            "--contact-sheet must name a .png file",
        ),
        "frames folder missing": (
            ["--render-frames", str(tmp_path / "nowhere")],
            "--render-frames: the folder",
        ),
    }
    for case, (args, expected) in cases.items():
        done = blender.run(
            blender.command(
                GENERATE, "--armature", "Armature", "--frames", "5", "--out", out, *args
            ),
            home,
        )
        assert done.returncode == 2, (case, done.returncode, done.stderr[-2000:])
        errors = [
            line for line in done.stderr.splitlines() if line.startswith("generate.py: error:")
        ]
        assert len(errors) == 1 and expected in errors[0], (case, done.stderr[-2000:])
        assert not (tmp_path / "o.blend").exists()
