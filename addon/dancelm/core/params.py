"""The generation parameters, defined once: name, type, default, limits and description of
each setting that the panel (scene.dancelm), the operator (dancelm.generate_continuation)
and job.Settings share. The panel's and the operator's properties are made from these
(param_props), and Settings takes its defaults from them, so all three agree.

The sampling settings (temperature, top_k, top_p, seed, variations, guidance, feet_on_floor)
are owned by the native
sampler: their defaults, limits and descriptions are defined once in
native/core/generate/sampling_settings.h and exported as dancelm_native.SAMPLING_SETTINGS.
The values below are a copy of that table, kept because the farm's shot-list checks import
this file without the native module; tests/python/addon/test_addon_pure_modules.py holds the copy
to the table (a new native setting fails that test until it is added here). A value beyond
the limits is the native module's error, reported as it is; top-p's lower end is open
(0 < p), so 0 is left to the native check. `frames` is the add-on's own (a scene length).

Standard library only, and no relative imports: scripts/dancelm_tools/addon_core.py loads this
file by its path for farm/shot_list.py, which checks shot lists against the same limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Param:
    name: str  # the property name (panel, operator) and the Settings field
    type: type  # int, float or bool
    default: float
    label: str
    description: str
    min: float | None = None  # the lowest value the native module accepts (None: no limit)
    max: float | None = None  # the highest (None: no limit)
    soft_max: float | None = None  # where the UI's slider ends (None: max)


PARAMS = (
    Param(
        "frames",
        int,
        120,
        "Frames to generate",
        "Scene frames to generate after the prompt",
        min=1,
        soft_max=3000,
    ),
    Param(
        "temperature",
        float,
        1.0,
        "Temperature",
        "Sharpens (below 1) or flattens (above 1) the model's choices; 0: always the most likely",
        min=0.0,
        soft_max=2.0,
    ),
    Param(
        "top_k",
        int,
        0,
        "Top-k",
        "Sample from the k most likely tokens only; 0: off",
        min=0,
        soft_max=256,
    ),
    Param(
        "top_p",
        float,
        1.0,
        "Top-p",
        "Sample from the most likely tokens that together reach this probability; 1: off",
        min=0.0,
        max=1.0,
    ),
    Param("seed", int, 0, "Seed", "Random seed; each variation has its own stream from it", min=0),
    Param(
        "variations",
        int,
        1,
        "Variations",
        "How many continuations to generate side by side",
        min=1,
        max=64,
        soft_max=16,
    ),
    Param(
        "guidance",
        float,
        1.0,
        "Guidance",
        "How strongly the dancer, genre, music and beats steer (classifier-free guidance); 1: "
        "none; left out, the model's recommended value",
        min=0.0,
        max=10.0,
        soft_max=4.0,
    ),
    Param(
        "feet_on_floor",
        bool,
        True,
        "Feet on the floor",
        "Planted feet stay where they land, the root follows them (models with contact channels)",
    ),
)
BY_NAME = {p.name: p for p in PARAMS}


def default(name: str):
    return BY_NAME[name].default


@dataclass
class Settings:
    """One run's settings (job.GenerationJob); the shared parameters default as in PARAMS."""

    armature: str = ""
    frames: int = default("frames")
    prompt_start: int | None = None  # None: the scene's frame range
    prompt_end: int | None = None
    controlled: list = field(default_factory=list)
    conditions: dict = field(default_factory=dict)  # group -> value ("" or missing: none)
    temperature: float = default("temperature")
    top_k: int = default("top_k")
    top_p: float = default("top_p")
    seed: int = default("seed")
    variations: int = default("variations")
    guidance: float | None = None  # None: the model file's recommended scale
    feet_on_floor: bool = default("feet_on_floor")
    model_path: str = ""
    threads: int = 0
    bvh_out: str = ""
    rig_preset: str = ""
