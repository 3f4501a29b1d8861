"""Scenario (Blender 4.2+): install the zip as an extension, which installs the native
module's wheel listed in its blender_manifest.toml, and generate with it."""

import sys

import bpy
import common

args = common.arguments()
ret = bpy.ops.extensions.package_install_files(
    filepath=args["zip"], repo="user_default", enable_on_install=True
)
cls = getattr(bpy.types, "DANCELM_OT_generate_continuation", None)
result = {"ret": sorted(ret), "operator": cls is not None}
if cls is not None:
    addon = sys.modules[cls.__module__.rsplit(".", 1)[0]]
    dn = addon.native_loader.native()
    result.update(package=addon.__name__, native_file=dn.__file__)
    scene, obj = common.build_scene(addon, fps=30, prompt_end=24, control_end=48)
    result["generate"] = sorted(
        bpy.ops.dancelm.generate_continuation(
            armature=obj.name,
            frames=12,
            controlled="left_elbow",
            model_path=args["model"],
            threads=1,
        )
    )
common.finish(args, result)
