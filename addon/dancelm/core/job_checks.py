"""The checks of a "Generate continuation" run that need no Blender (job.py's prepare phase
calls them with what it read from the scene): the armature named, the conditioning values
against the model's vocabulary, the rig's mapping, the controlled joints and their keys.
Each problem is a ValueError whose message names the object, joint, bone, group or value
and what was expected; job.py reports it as a JobError before the scene is touched.
"""

from __future__ import annotations

from . import condition_words
from .mapping import PRESETS, SMPL_JOINTS


def check_armature(name: str, object_type: str | None) -> None:
    """The object the run works on: `name` as set, `object_type` the type of the object of
    that name (Blender's ARMATURE, MESH, ...) or None when there is none."""
    if not name:
        raise ValueError("no armature given (set 'armature' to an armature object's name)")
    if object_type is None:
        raise ValueError(f"no object named '{name}'")
    if object_type != "ARMATURE":
        raise ValueError(f"object '{name}' is a {object_type.lower()}, not an armature")


def resolve_conditions(asked: dict, vocab: dict, model_name: str) -> dict:
    """group -> value of the model's vocabulary for the asked conditions (an alias or another
    case, AIST++'s gKR for krump, stands for its value; empty: none). A group the model lacks
    may stay unasked (empty)."""
    out = {}
    for group, value in asked.items():
        if group not in vocab and not value:  # a group this model lacks, not asked for
            continue
        if group not in vocab:
            raise ValueError(
                f"unknown conditioning group '{group}' (the model has {', '.join(vocab)})"
            )
        value = condition_words.resolve(group, value or "none", vocab[group])
        if value not in vocab[group]:
            raise ValueError(
                f"unknown {group} '{value}' for model {model_name} "
                f"(known: {', '.join(vocab[group])})"
            )
        out[group] = value
    return out


def check_mapped(count: int, armature: str) -> None:
    """A rig mapping of `count` joints on the armature: at least one."""
    if count == 0:
        example = ", ".join(f"'{j}'" for j in SMPL_JOINTS[:3])
        raise ValueError(
            f"armature '{armature}' has no bones that a rig preset maps to SMPL "
            f"(presets: {', '.join(PRESETS)}; expected bones such as "
            f"{example})"
        )


def unmapped_joints_warning(joints, bones: dict, armature: str) -> str | None:
    """A warning naming the model's joints that have no bone on the armature, or None."""
    missing = [j for j in joints if j not in bones]
    if not missing:
        return None
    return (
        f"armature '{armature}' lacks bones for {', '.join(missing)}; "
        "they are generated but not written"
    )


def controlled_joints(asked, joints, bones: dict, armature: str) -> list:
    """The asked controlled joints, each once in the asked order: 'root' or a joint the model
    generates (`joints`) with a bone on the armature (`bones`: joint -> bone)."""
    controllable = ["root"] + list(joints)
    out = []
    for joint in asked:
        if joint not in controllable:
            raise ValueError(
                f"controlled joint '{joint}' is not one the model generates "
                f"(controllable: {', '.join(controllable)})"
            )
        if joint != "root" and joint not in bones:
            raise ValueError(f"controlled joint '{joint}' has no bone on armature '{armature}'")
        if joint not in out:
            out.append(joint)
    return out


def controlled_keys_warnings(
    controlled, bones: dict, keyed: dict, last_frame: float, action: str
) -> list[str]:
    """Every controlled joint but the root needs rotation keys in the action (`keyed`:
    bone -> its last keyed frame); a warning for each whose keys end before `last_frame`
    (it holds its last pose from there)."""
    warnings = []
    for joint in controlled:
        if joint == "root":
            continue
        bone = bones[joint]
        if bone not in keyed:
            raise ValueError(
                f"controlled joint '{joint}': bone '{bone}' has no rotation keys in "
                f"action '{action}'"
            )
        if keyed[bone] < last_frame:
            warnings.append(
                f"controlled joint '{joint}': keys end at frame {keyed[bone]:g}, "
                f"it holds that pose up to frame {last_frame}"
            )
    return warnings
