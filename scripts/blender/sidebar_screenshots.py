"""The DanceLM sidebar in a real Blender window, as an animator meets it: screenshots at the
sidebar's default width for the README, and a report of what a click did (the modal run
with its progress, the timeline, the variations; ESC cancelling a second run).

    xvfb-run -a -s "-screen 0 1280x1200x24" blender --factory-startup --enable-event-simulate \\
        scene.blend --python scripts/blender/sidebar_screenshots.py -- --out-dir docs/images \\
        [--model FILE] [--frames 120] [--variations 2] [--genre G] \\
        [--report report.json] [--escape-run]

scene.blend: e.g. out/demo/scene.blend (scripts/blender/demo_scene.py). The add-on is the one
installed in Blender, or else this checkout's (addon/, native module from
$DANCELM_BUILD_DIR, default build/). Needs a window (Blender without --background; Xvfb
gives one on a machine without a display): Blender as a Python module has none.
--enable-event-simulate lets the script switch the sidebar to the DanceLM tab (Ctrl+Wheel
over the tabs) and press ESC; the UI scale is set so that the window draws at 72 dpi (UI
scale 1), where the sidebar is 220 px wide. Writes sidebar-<blender>.png (the panel before
the click), sidebar-progress-<blender>.png (during the run), statusbar-progress-<blender>.png
(the status bar then) and sidebar-after-<blender>.png (the variations, the timeline).
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import traceback

import bpy

# Blender's --python puts no folder on sys.path: the loader beside this file does.
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
import blender_addon
import panel_layout


def addon_package():
    return blender_addon.ensure_addon(with_preferences=True)


argv = blender_addon.script_argv()
ap = argparse.ArgumentParser(prog="sidebar_screenshots.py")
ap.add_argument("--out-dir", required=True)
ap.add_argument("--model", default="")
ap.add_argument("--frames", type=int, default=120)
ap.add_argument("--variations", type=int, default=2)
ap.add_argument(
    "--genre", default="", help="a genre of the model's vocabulary to pick in the panel"
)
ap.add_argument("--report", default="")
ap.add_argument(
    "--height", type=int, default=720, help="pixels of the sidebar's top kept in a screenshot"
)
ap.add_argument(
    "--escape-run", action="store_true", help="then start a second run and cancel it with ESC"
)
ap.add_argument("--tag", default=f"blender-{bpy.app.version[0]}.{bpy.app.version[1]}")
a = ap.parse_args(argv)
os.makedirs(a.out_dir, exist_ok=True)
addon = addon_package()
report = {"blender": bpy.app.version_string, "steps": []}
drawn = {"count": 0, "width": None}
_draw = addon.panel.DANCELM_PT_panel.draw


def counting_draw(self, context):
    """The panel's own draw; counts calls, so the script knows its tab is showing."""
    if getattr(context, "region", None) is not None:  # not the recording layout's draws
        drawn["count"] += 1
        drawn["width"] = context.region.width
    return _draw(self, context)


addon.panel.DANCELM_PT_panel.draw = counting_draw


def where():
    window = bpy.context.window_manager.windows[0]
    area = next(ar for ar in window.screen.areas if ar.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "UI")
    return window, area, region


def crop(shot: str, out: str, x: int, y: int, w: int, h: int) -> None:
    """Saves the rectangle (window pixels, origin bottom left) of a screenshot as PNG."""
    import numpy as np

    image = bpy.data.images.load(shot)
    W, H = image.size
    pixels = np.empty(W * H * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    part = pixels.reshape(H, W, 4)[y : y + h, x : x + w].copy()
    bpy.data.images.remove(image)
    piece = bpy.data.images.new(
        os.path.basename(out), width=part.shape[1], height=part.shape[0], alpha=True
    )
    piece.pixels.foreach_set(part.ravel())
    piece.filepath_raw = out
    piece.file_format = "PNG"
    piece.save()
    bpy.data.images.remove(piece)


def screenshot(name: str, status_bar: str = "") -> None:
    window, area, region = where()
    full = os.path.join(a.out_dir, f".{name}-full.png")
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screenshot(filepath=full)
    h = min(region.height, a.height)  # the top of the sidebar: the panels, not the viewport below
    crop(
        full,
        os.path.join(a.out_dir, f"{name}-{a.tag}.png"),
        region.x,
        region.y + region.height - h,
        region.width,
        h,
    )
    if status_bar:
        crop(
            full,
            os.path.join(a.out_dir, f"{status_bar}-{a.tag}.png"),
            window.width - 640,
            0,
            640,
            26,
        )
    os.remove(full)
    report["steps"].append(name)


def step_setup():
    prefs = bpy.context.preferences
    prefs.view.ui_scale = prefs.view.ui_scale * 72.0 / prefs.system.dpi  # draw at 72 dpi
    addon_prefs = prefs.addons[addon.__name__].preferences
    addon_prefs.model_path = a.model
    addon_prefs.threads = 1
    window, area, region = where()
    area.spaces.active.show_region_ui = True
    scene = bpy.context.scene
    armature = next(o for o in scene.objects if o.type == "ARMATURE")
    for o in scene.objects:
        o.select_set(o == armature)
    bpy.context.view_layer.objects.active = armature
    s = scene.dancelm
    s.frames, s.variations, s.seed = a.frames, a.variations, 3
    if a.genre:
        s.genre = a.genre
    s.show_left_arm = s.show_right_arm = True
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.dancelm.control_keyed_bones()
    report["before"] = [scene.frame_start, scene.frame_end, scene.frame_current]
    joints = ("root",) + tuple(addon.mapping.SMPL_JOINTS)
    report["controlled"] = sorted(j for j in joints if getattr(s.controlled, j))
    return 0.5


tab = {"presses": 0, "seen": 0}


def step_tab() -> bool:
    """True once the DanceLM panel has drawn since the last Ctrl+Wheel over the sidebar's
    tabs (its tab is showing); else turns the wheel again."""
    if drawn["count"] > tab["seen"]:
        report["tab_presses"] = tab["presses"]
        report["region_width"] = drawn["width"]
        return True
    if tab["presses"] >= 8:
        raise RuntimeError("the DanceLM tab never showed")
    window, area, region = where()
    x, y = region.x + region.width - 8, region.y + region.height // 2  # over the tabs
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", ctrl=True, x=x, y=y)
    tab["presses"] += 1
    tab["seen"] = drawn["count"]
    return False


def step_click():
    window, area, region = where()
    log = panel_layout.draw_panel(addon.panel.DANCELM_PT_panel)
    button = panel_layout.button(log, "dancelm.generate_from_panel")
    report["button"] = button
    with bpy.context.temp_override(window=window, area=area, region=region):
        report["click"] = sorted(bpy.ops.dancelm.generate_from_panel("INVOKE_DEFAULT", **button))
    report["running_after_click"] = addon.progress.state["running"]


def after_run():
    scene = bpy.context.scene
    s = scene.dancelm
    report["after"] = [scene.frame_start, scene.frame_end, scene.frame_current]
    report["listed"] = [item.action.name for item in s.results if item.action]
    arm = s.results_armature
    report["assigned"] = arm.animation_data.action.name if arm and arm.animation_data else None


def step_escape():
    window, area, region = where()
    report["escape_actions_before"] = sorted(x.name for x in bpy.data.actions)
    report["escape_range_before"] = [bpy.context.scene.frame_end, bpy.context.scene.frame_current]
    bpy.context.scene.dancelm.frames = 3000  # long enough to be running when ESC comes
    button = panel_layout.button(
        panel_layout.draw_panel(addon.panel.DANCELM_PT_panel), "dancelm.generate_from_panel"
    )
    with bpy.context.temp_override(window=window, area=area, region=region):
        report["escape_click"] = sorted(
            bpy.ops.dancelm.generate_from_panel("INVOKE_DEFAULT", **button)
        )


def finish():
    if a.report:
        with open(a.report, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=1)
    bpy.ops.wm.quit_blender()


plan = ["setup", "tab", "shot_idle", "click", "wait_progress", "wait_end", "shot_after"]
if a.escape_run:
    plan += ["escape", "wait_escape_progress", "press_escape", "wait_escape_end"]
state = {"k": 0, "ticks": 0}


def tick():
    """Runs the plan one step at a time from a timer, so Blender draws in between."""
    try:
        name = plan[state["k"]]
        state["ticks"] += 1
        if state["ticks"] > 3000:
            raise RuntimeError(f"step '{name}' did not finish")
        done = True
        if name == "setup":
            step_setup()
        elif name == "tab":
            done = step_tab()
        elif name == "shot_idle":
            screenshot("sidebar")
        elif name == "click":
            step_click()
        elif name == "wait_progress":
            st = addon.progress.state
            done = not st["running"] or st["done"] >= max(3, st["total"] // 3)
            if done and st["running"]:
                report["progress_summary"] = addon.progress.summary()
                report["progress_fraction"] = addon.progress.fraction()
                screenshot("sidebar-progress", status_bar="statusbar-progress")
        elif name == "wait_end":
            done = not addon.progress.state["running"]
            if done:
                after_run()
        elif name == "shot_after":
            for g in addon.body_parts.GROUPS:  # folded, so the list of variations shows
                setattr(bpy.context.scene.dancelm, f"show_{g.id}", False)
            done = state["ticks"] > 2  # a redraw in between
            if done:
                screenshot("sidebar-after")
        elif name == "escape":
            step_escape()
        elif name == "wait_escape_progress":
            st = addon.progress.state
            done = not st["running"] or st["done"] >= 2
        elif name == "press_escape":
            window, _, region = where()
            x, y = region.x + region.width // 2, region.y + region.height // 2
            window.event_simulate(type="ESC", value="PRESS", x=x, y=y)
            window.event_simulate(type="ESC", value="RELEASE", x=x, y=y)
        elif name == "wait_escape_end":
            done = not addon.progress.state["running"]
            if done:
                report["escape_actions_after"] = sorted(x.name for x in bpy.data.actions)
                report["escape_range_after"] = [
                    bpy.context.scene.frame_end,
                    bpy.context.scene.frame_current,
                ]
        if done:
            state["k"] += 1
            state["ticks"] = 0
        if state["k"] >= len(plan):
            finish()
            return None
        return 0.2
    except Exception:
        report["error"] = traceback.format_exc()
        finish()
        return None


bpy.app.timers.register(tick, first_interval=1.0)
