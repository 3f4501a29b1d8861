"""Feet on the floor in the add-on (no bpy here): the contact properties written into each
variation's action, the line that reports the sampler's contact step, and what happens to a
rig's IK legs.

A model with contact channels says per frame which feet are planted. Each variation's action
keys them, 0 or 1 with constant interpolation, as the armature object's custom properties
CONTACT_PROPERTIES, so an animator can drive their own IK pinning from them. The feet
themselves are written as every bone is: on a generated Rigify rig, whose limbs the mapping
switches to FK, that is the FK leg bones; the IK foot controls are not moved.
"""

from __future__ import annotations

CONTACT_PROPERTIES = ("dancelm_contact_left_foot", "dancelm_contact_right_foot")


def leg_ik_note(settings: dict) -> str:
    """ "" when the mapping's rig settings (bone -> {property: value}) switch no IK leg;
    else the line saying that the legs go to FK and where the feet are keyed."""
    legs = sorted(b for b, props in (settings or {}).items() if "IK_FK" in props and "thigh" in b)
    if not legs:
        return ""
    return (
        f"IK legs switched to FK ({', '.join(legs)}): the feet are keyed on the FK leg bones, "
        "not the IK controls; the dancelm_contact_* properties mark the planted frames"
    )


def contact_summary(reports) -> str:
    """One line on the contact step from Model.generate's return_contact reports (one dict
    per variation): the foot-frames planted and what is left of the second foot's IK error;
    "" when there are none (a model without contact channels)."""
    if reports is None:
        return ""
    ran = [r for r in reports if r["frames"]]
    if not ran:
        return "feet on the floor: off (the model's contact frames are in the action)"
    held = sum(r["held_foot_frames"] for r in ran)
    mean = sum(r["mean_error"] * r["held_foot_frames"] for r in ran) / max(held, 1)
    worst = max(r["max_error"] for r in ran)
    planted = sum(r["planted_foot_frames"] for r in ran)
    return (
        f"feet on the floor: {planted} foot-frames planted, {held} held by IK beside the "
        f"anchor (error mean {1000 * mean:.1f} mm, max {1000 * worst:.1f} mm)"
    )
