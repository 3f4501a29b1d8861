#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs and builds what is missing, packages
# the Blender add-on with the bundled demo model, installs it into headless Blender, then
# in Blender: a scene with an SMPL-proportioned rig whose 2 s prompt is a real AIST++ dance
# take the model never trained on (a Lock freestyle of the validation split, on its own
# floor; retargeted with the add-on's code; the rest pose when ../shared/data is absent)
# and a short arm gesture keyed by hand after it, a continuation generated with the
# bundled model conditioned on those arm keys, the take's genre and its tempo and beat
# phase, saved as demo.blend, a BVH, a preview video and a contact sheet of the
# continuation. Prints where they are and how long generation took.
#
#   DANCELM_DEMO_OUT    output folder (default out/demo)
#   DANCELM_DEMO_MODEL  another model file instead of the bundled one
#   DANCELM_DEMO_FRAMES frames to generate (default 240, after a 60-frame prompt)
#   DANCELM_DEMO_TAKE   the take (BVH, or an AIST++/AMASS npz) whose motion is the prompt
#                       (default $DANCELM_SHARED_DATA/aistpp/gLO_sFM_cAll_d14_mLO0_ch08.npz,
#                       else cmu/60_13_scaled.bvh, a salsa take; both held out for validation;
#                       DANCELM_SHARED_DATA defaults to ../shared/data)
#   DANCELM_DEMO_WHEEL  0: no native wheel in the zip (it is only for Blender 4.2+
#                       extensions; building it the first time takes a few minutes)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"

OUT="${DANCELM_DEMO_OUT:-$DANCELM_ROOT/out/demo}"
BUNDLED="$DANCELM_ROOT/addon/dancelm/models/demo.safetensors"
MODEL="${DANCELM_DEMO_MODEL:-$BUNDLED}"
FRAMES="${DANCELM_DEMO_FRAMES:-240}"
PY="$DANCELM_ROOT/.venv/bin/python"
SHARED="${DANCELM_SHARED_DATA:-$DANCELM_ROOT/../shared/data}"
TAKE="${DANCELM_DEMO_TAKE:-}"
if [ -n "$TAKE" ] && [ ! -f "$TAKE" ]; then
  echo "demo: DANCELM_DEMO_TAKE: no such file '$TAKE'" >&2
  exit 2
fi
for default_take in "$SHARED/aistpp/gLO_sFM_cAll_d14_mLO0_ch08.npz" "$SHARED/cmu/60_13_scaled.bvh"; do
  if [ -z "$TAKE" ] && [ -f "$default_take" ]; then
    TAKE="$default_take"
  fi
done
if [ ! -f "$MODEL" ]; then
  echo "demo: the model $MODEL is missing (the bundled demo model is trained by the model" \
       "pipeline; set DANCELM_DEMO_MODEL to use another model file)" >&2
  exit 2
fi
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"

# Blender's user folders for this job only: installing the add-on leaves the real Blender
# configuration alone.
for kind in CONFIG SCRIPTS DATAFILES RESOURCES EXTENSIONS; do
  export "BLENDER_USER_$kind=$OUT/blender-user/${kind,,}"
done
BLENDER=(blender --background --factory-startup --python-exit-code 1)

echo "== Packaging the add-on"
PACKAGE=("$PY" "$DANCELM_ROOT/scripts/package_addon.py" --out "$OUT/dancelm-addon.zip" --model "$MODEL")
if [ "${DANCELM_DEMO_WHEEL:-1}" != "0" ]; then
  "${PACKAGE[@]}" --build-wheel || {
    echo "demo: building the native wheel failed; packaging without it (Blender 4.2+ extension install needs it)" >&2
    "${PACKAGE[@]}" --no-wheel; }
else
  "${PACKAGE[@]}" --no-wheel
fi
"${BLENDER[@]}" --python-expr "import bpy; bpy.ops.preferences.addon_install(filepath='$OUT/dancelm-addon.zip', overwrite=True)" \
  > "$OUT/install.log" 2>&1 || { cat "$OUT/install.log" >&2; exit 1; }

echo "== Scene: SMPL-proportioned rig, a dance take as the prompt, arm gesture keyed by hand"
# The take as BVH (an npz is converted), its genre in the model's words, its tempo and beat.
TAKE_ARGS=()
MUSIC_ARGS=()
GENRE=none
if [ -n "$TAKE" ]; then
  PROMPT_JSON="$("$PY" "$DANCELM_ROOT/scripts/demo_prompt.py" "$MODEL" "$TAKE" \
    --bvh-out "$OUT/prompt_take.bvh" --start 4)"
  field() { "$PY" -c 'import json, sys; print(json.loads(sys.argv[1]).get(sys.argv[2], ""))' "$PROMPT_JSON" "$1"; }
  TAKE_ARGS=(--take "$(field bvh)" --take-start 4)
  GENRE="$(field genre)"
  if [ -n "$(field bpm)" ]; then
    MUSIC_ARGS=(--music-source TEMPO --music-bpm "$(field bpm)" --music-first-beat "$(field first_beat_frame)")
  fi
else
  echo "demo: no motion capture at $SHARED (set DANCELM_SHARED_DATA or DANCELM_DEMO_TAKE); the prompt is the rest pose"
fi
"${BLENDER[@]}" --python "$DANCELM_ROOT/scripts/blender/demo_scene.py" -- --out "$OUT/scene.blend" \
  --prompt-end 60 --gesture-end $((60 + FRAMES)) "${TAKE_ARGS[@]}" > "$OUT/scene.log" 2>&1 \
  || { grep -v '^Fra:' "$OUT/scene.log" | tail -20 >&2; exit 1; }
grep '^demo_scene.py:' "$OUT/scene.log"

echo "== Generating $FRAMES frames (genre '$GENRE', ${MUSIC_ARGS[*]:-no beat}, arms controlled) and rendering the preview"
MODEL_ARGS=()
[ "$MODEL" != "$BUNDLED" ] && MODEL_ARGS=(--model "$MODEL")
blender --background "$OUT/scene.blend" --python "$DANCELM_ROOT/scripts/blender/generate.py" -- \
  --armature SMPL --frames "$FRAMES" --controlled left_shoulder,left_elbow,right_shoulder,right_elbow \
  --genre "$GENRE" "${MUSIC_ARGS[@]}" --seed 1 "${MODEL_ARGS[@]}" \
  --out "$OUT/demo.blend" --bvh "$OUT/demo.bvh" --render "$OUT/demo.mp4" \
  --contact-sheet "$OUT/demo_contact_sheet.png" \
  > "$OUT/generate.log" 2>&1 || { grep -v '^Fra:' "$OUT/generate.log" | tail -20 >&2; exit 1; }
grep '^generate.py:' "$OUT/generate.log"
echo
echo "demo: wrote $OUT/demo.blend, $OUT/demo.bvh, $OUT/demo.mp4 and $OUT/demo_contact_sheet.png" \
     "(add-on: $OUT/dancelm-addon.zip)"
