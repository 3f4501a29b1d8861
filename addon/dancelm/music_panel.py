"""The panel's Music box (a sub-panel of DanceLM): which beats the generation follows —
none, the scene's sound, the timeline markers, a file of beat times or a typed tempo and
first-beat frame — and, for the scene's sound, the detected tempo ("118 BPM, first beat at
frame 12") once "Detect beats" ran. The settings live on scene.dancelm_music; the Generate
button passes them to the operator as its music_* properties (to_operator), and the
operator finds the beats again from the scene when it runs (music_io.beats_of_scene)."""

from __future__ import annotations

import bpy

from . import music_io, text_fit
from .core import music

SOURCE_ITEMS = [
    ("NONE", "None", "No beat: the model dances without a tempo"),
    ("SCENE", "Follow the scene's sound", "Track the beats of the scene's sound strips"),
    ("MARKERS", "Timeline markers", "Every timeline marker is a beat"),
    ("FILE", "Beat file", "A file of beat times (seconds from the scene's first frame)"),
    ("TEMPO", "Tempo", "A typed tempo and the frame of a beat"),
]


def _annotations() -> dict:
    return {
        "music_source": bpy.props.EnumProperty(
            name="Music",
            items=SOURCE_ITEMS,
            default="NONE",
            description="Which beats the generated dance follows",
        ),
        "music_bpm": bpy.props.FloatProperty(
            name="Tempo (BPM)",
            default=120.0,
            min=1.0,
            max=1000.0,
            soft_min=60.0,
            soft_max=200.0,
            description="The tempo in beats per minute",
        ),
        "music_first_beat": bpy.props.FloatProperty(
            name="First beat",
            default=1.0,
            description="A scene frame on which a beat falls",
        ),
        "music_beats_file": bpy.props.StringProperty(
            name="Beat file",
            default="",
            subtype="FILE_PATH",
            description="A text file of beat times in seconds, one a line",
        ),
    }


def operator_annotations() -> dict:
    """The operator's music_* properties (same names as the scene's settings)."""
    return _annotations()


def settings_of(props) -> music.MusicSettings:
    """The MusicSettings of a property holder (the scene's settings or an operator)."""
    return music.MusicSettings(
        props.music_source, props.music_bpm, props.music_first_beat, props.music_beats_file
    )


def to_operator(op, scene) -> None:
    s = scene.dancelm_music
    for name in _annotations():
        setattr(op, name, getattr(s, name))


class DANCELM_PG_music(bpy.types.PropertyGroup):
    __annotations__ = {
        **_annotations(),
        "detected": bpy.props.StringProperty(
            name="Detected", default="", description="What Detect beats found"
        ),
        "detected_message": bpy.props.StringProperty(name="Detected (fold)", default=""),
    }


class DANCELM_OT_detect_beats(bpy.types.Operator):
    bl_idname = "dancelm.detect_beats"
    bl_label = "Detect beats"
    bl_description = "Find the tempo and the beats of the Music box's source and show them"
    bl_options = {"REGISTER"}

    def execute(self, context):
        s = context.scene.dancelm_music
        try:
            beats = music_io.beats_of_scene(
                context.scene,
                s.music_source,
                s.music_bpm,
                s.music_first_beat,
                s.music_beats_file,
            )
        except (ValueError, ImportError) as e:
            s.detected, s.detected_message = "", ""
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        s.detected = beats.summary() if beats is not None else ""
        s.detected_message = beats.message if beats is not None else ""
        if beats is not None:
            self.report({"INFO"}, beats.summary())
            if beats.message:
                self.report({"WARNING"}, beats.message)
        return {"FINISHED"}


class DANCELM_PT_music(bpy.types.Panel):
    bl_label = "Music"
    bl_idname = "DANCELM_PT_music"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "DanceLM"
    bl_parent_id = "DANCELM_PT_panel"
    bl_order = 1

    def draw(self, context):
        layout = self.layout
        s = context.scene.dancelm_music
        layout.prop(s, "music_source", text="")
        if s.music_source == "TEMPO":
            col = layout.column(align=True)
            col.prop(s, "music_bpm")
            col.prop(s, "music_first_beat")
            fold = music.native().fold_tempo(s.music_bpm)
            if fold["message"]:
                text_fit.wrapped_label(layout, context, fold["message"], icon="INFO")
            return
        if s.music_source == "FILE":
            layout.prop(s, "music_beats_file", text="")
        if s.music_source == "NONE":
            return
        layout.operator("dancelm.detect_beats", icon="SOUND")
        if s.detected:
            text_fit.wrapped_label(layout, context, s.detected)
        if s.detected_message:
            text_fit.wrapped_label(layout, context, s.detected_message, icon="INFO")


classes = (DANCELM_PG_music, DANCELM_OT_detect_beats, DANCELM_PT_music)


def register_properties():
    bpy.types.Scene.dancelm_music = bpy.props.PointerProperty(type=DANCELM_PG_music)


def unregister_properties():
    del bpy.types.Scene.dancelm_music
