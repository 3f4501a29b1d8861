"""Rig presets: the mapping engine's rig-family profiles (native/core/mapping/rig_profiles.cpp:
SMPL and the Meshcapade add-on's names, Mixamo, Rigify's metarig, generated FK controls and
DEF- deform skeleton, the CMU BVH names, Daz Genesis and the Daz/SecondLife BVH), as
core/mapping.PRESETS holds them. The engine owns them: what a family needs beyond its joint
names (chains, position bones, rig settings, follows, the root motion bone, priority) is data
there, and there a new family is added.

Importing this module is kept for the callers that import it to have the presets registered;
PRESETS is filled when core/mapping is imported.
"""

from __future__ import annotations

from .mapping import PRESETS

__all__ = ["PRESETS"]
