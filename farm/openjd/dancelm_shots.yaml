# DanceLM shots on a render farm: an Open Job Description job template (jobtemplate-2023-09).
#
# One step, "Shot", whose parameter space is the shot list: one task per row, numbered as
# the rows are (1 = the first shot). Each task runs the same per-shot command as
# scripts/batch.py does locally (batch.py runs it for the one shot named by --shot), with
# the same resume rule: a task whose shot is already done skips it, so a retried or
# re-submitted job only redoes what is missing.
#
# Check it:  openjd check farm/openjd/dancelm_shots.yaml
# Run it locally (two shots, one after the other):
#   openjd run farm/openjd/dancelm_shots.yaml --step Shot -p ShotList=$PWD/shots.csv \
#       -p Shots=1-2 -p OutputRoot=$PWD/out -p DancelmDir=$PWD
# On AWS Deadline Cloud (or any scheduler that reads the spec) submit the same file with the
# same parameters. `python3 scripts/batch.py SHOTS --check` validates the shot list and
# prints how many rows it has (Shots=1-N).
specificationVersion: jobtemplate-2023-09
name: "DanceLM shots: {{RawParam.ShotList}}"
description: >
  Continues the dance of every shot of a DanceLM shot list (docs/FORMAT.md, "Shot list")
  with scripts/blender/generate.py in headless Blender, one task per shot.
parameterDefinitions:
  - name: ShotList
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The shot list (.json or .csv). Its rows' scenes and models are relative to its folder.
  - name: Shots
    type: STRING
    default: "1"
    description: >
      Which rows run, as a range expression of row numbers: 1-12 for twelve shots,
      1-4,7 for some of them.
  - name: OutputRoot
    type: PATH
    objectType: DIRECTORY
    dataFlow: OUT
    description: The folder the rows' output paths (out, bvh, preview) are relative to; logs go to its logs/ folder.
  - name: Model
    type: PATH
    objectType: FILE
    dataFlow: IN
    default: ""
    description: The model file of the rows that name none (empty - the add-on's preference, else its bundled model).
  - name: DancelmDir
    type: PATH
    objectType: DIRECTORY
    dataFlow: IN
    description: The dancelm checkout on the workers (its scripts/batch.py and
      scripts/blender/generate.py run each shot).
  - name: Blender
    type: STRING
    default: blender
    description: The Blender executable on the workers, or a Python with the bpy module (a name starting with 'python').
  - name: Python
    type: STRING
    default: python3
    description: The Python that runs scripts/batch.py on the workers (the standard library is all it needs).
steps:
  - name: Shot
    parameterSpace:
      taskParameterDefinitions:
        - name: Shot
          type: INT
          range: "{{Param.Shots}}"
    script:
      actions:
        onRun:
          command: "{{Param.Python}}"
          args:
            - "{{Param.DancelmDir}}/scripts/batch.py"
            - "{{Param.ShotList}}"
            - "--shot"
            - "{{Task.Param.Shot}}"
            - "--jobs"
            - "1"
            - "--output-root"
            - "{{Param.OutputRoot}}"
            - "--model"
            - "{{Param.Model}}"
            - "--blender"
            - "{{Param.Blender}}"
