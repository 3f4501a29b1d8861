"""Blender 4.2+ installs the same zip as an extension: the manifest's wheel provides the
native module."""

import zipfile

import pytest
from conftest import Blender


def test_manifest_lists_the_bundled_wheel(extension_zip):
    with zipfile.ZipFile(extension_zip) as z:
        manifest = z.read("dancelm/blender_manifest.toml").decode()
        wheels = [n for n in z.namelist() if n.startswith("dancelm/wheels/") and n.endswith(".whl")]
    assert len(wheels) == 1
    assert f'wheels = ["./wheels/{wheels[0].split("/")[-1]}"]' in manifest
    assert 'id = "dancelm"' in manifest and 'blender_version_min = "4.2.0"' in manifest


def test_install_as_extension_uses_the_wheel(extension_zip, tiny_model, tmp_path):
    blender = Blender("bpy-5")
    if blender.available():
        pytest.skip(blender.available())
    r = blender.scenario(
        "install_extension", {"zip": str(extension_zip), "model": str(tiny_model)}, tmp_path
    )
    assert r["ret"] == ["FINISHED"] and r["operator"]
    assert r["package"] == "bl_ext.user_default.dancelm"
    assert "site-packages" in r["native_file"], r["native_file"]
    assert r["generate"] == ["FINISHED"]
