"""Scenario: a scene with sound strips (a drum track placed at a frame offset, a muted
strip at another tempo, which must not count), the beats the Music box detects, a run of
the operator with "Follow the scene's sound", and the beats it passes to the sampler."""

import os

import bpy
import common

from dancelm_tools import synth_audio  # the test music

args = common.arguments()

addon = common.install_addon(args["zip"])
result = {"blender": bpy.app.version_string}
fps = args["fps"]
scene, obj = common.build_scene(addon, fps=fps, prompt_end=24, control_end=24)

track = synth_audio.drums(args["bpm"], args["first_beat"], seconds=12.0, rate=22050)
other = synth_audio.drums(93.0, 0.1, seconds=12.0, rate=22050)
folder = args["folder"]
song, muted_song = os.path.join(folder, "song.wav"), os.path.join(folder, "muted.wav")
synth_audio.write_wav(song, track.samples, track.rate, encoding="pcm24", channels=2)
synth_audio.write_wav(muted_song, other.samples, other.rate)
ed = scene.sequence_editor_create()
strips = ed.strips if hasattr(ed, "strips") else ed.sequences  # 4.4+ / 3.4
strip = strips.new_sound("song", song, 1, args["strip_frame"])
muted = strips.new_sound("muted", muted_song, 2, 1)
muted.mute = True
result["strips"] = [s.name for s in addon.music_io.sound_strips(scene)]
result["counted"] = [
    s.name
    for s in addon.music_io.sound_strips(scene)
    if not addon.music.why_not_counted(addon.music_io.strip_of(s, scene))
]

# The Music box: Detect beats, as its button does.
settings = scene.dancelm_music
settings.music_source = "SCENE"
result["detect"] = sorted(bpy.ops.dancelm.detect_beats())
result["detected"] = settings.detected
beats = addon.music_io.beats_of_scene(scene, "SCENE")
result["scene_beat_frames"] = list(beats.scene_frames)
result["bpm"] = beats.bpm
result["true_scene_beat_frames"] = [args["strip_frame"] + t * fps for t in track.beats]

# A run: the operator's settings carry the beats to the sampler (on its timeline).
job_settings = addon.params.Settings(
    armature=obj.name, frames=24, model_path=args["model"], threads=1
)
job = addon.job.GenerationJob(
    scene, job_settings, music_settings=addon.music.MusicSettings(source="SCENE")
)
result["prompt_origin"] = job.timeline.prompt_times()[0]
result["model_fps"] = job.timeline.model_fps
result["sampler_kwargs"] = job.sampler_beats.kwargs()


def generate_following_the_sound(model_path: str) -> dict:
    """A run of the operator with "Follow the scene's sound": its result, its error and the
    beats the new action's metadata records."""
    before = obj.animation_data.action
    try:
        ret = bpy.ops.dancelm.generate_continuation(
            "EXEC_DEFAULT",
            armature=obj.name,
            frames=24,
            model_path=model_path,
            threads=1,
            music_source="SCENE",
        )
        run = {"ret": sorted(ret), "error": ""}
    except RuntimeError as e:  # background mode: a reported error raises
        run = {"ret": ["CANCELLED"], "error": str(e)}
    new = obj.animation_data.action
    run["metadata_beats"] = new["dancelm"]["beats"] if "dancelm" in new else None
    obj.animation_data.action = before  # the next run continues the same prompt
    return run


# A flat GPT takes no beats (it refuses them by name); a frame model with beat inputs follows.
result["flat"] = generate_following_the_sound(args["model"])
result["with_beat_inputs"] = generate_following_the_sound(args["beat_model"])
common.finish(args, result)
