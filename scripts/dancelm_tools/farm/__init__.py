"""The farm runtime: the shot list (shot_list), one shot's run in its own headless Blender
(shot_run) and the batch of them (batch), behind scripts/batch.py and the farm templates in
farm/. Standard library only, like the modules of dancelm_tools it uses (cli, output_paths,
addon_core, model_header): a farm dispatcher runs it with whatever python3 the worker has,
no torch or numpy; the mapping engine and the sampler run inside the Blender processes it
starts. tests/python/tools/test_farm_runtime.py checks it with torch and numpy made unimportable.
"""
