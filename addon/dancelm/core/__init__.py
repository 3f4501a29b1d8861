"""The add-on's logic that needs no Blender: nothing under core/ imports bpy, so tests/python
imports it in plain Python (with the native module from the build folder).

- mapping: which bone of a rig drives each SMPL joint (presets, detection, the JSON form);
  rig_presets: the rig families it knows.
- params: the generation parameters (defaults and limits) that the panel, the operator and
  job.Settings are made from.
- timeline: the model's frames on the scene's timeline; controls: what comes back exactly as
  keyed; body_parts: control by body part; condition_words: conditioning values in words.
- rotations: rotation conversions between Blender's rotation modes and matrices (numpy).
- variation_files: the names of the BVH files of several variations.
- text_wrap: wrapping a message into lines of a given width.
- output_paths: checks that outputs can be written, and the one temporary name a file is
  written under before it is renamed into place.
- job_checks: the generate run's checks that need no Blender (armature, conditions, mapping,
  controlled joints and their keys).
- native_loader: finds and imports dancelm_native.
The Blender side (operators, panels, properties, reading and writing keys) is the add-on's
top-level modules.
"""
