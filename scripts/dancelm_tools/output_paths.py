"""Checks that outputs can be written, before the work (a file's folder takes new files, a
file's name is not a folder, a run folder exists or can be made), and the one way a file is
written (under its temporary name, then renamed: temporary_name, write_via_temporary): the
add-on's bpy-free addon/dancelm/core/output_paths.py (dancelm_tools.addon_core), so that the
tools, the add-on and the batch share one set of rules. Each check raises ValueError naming
the path.
"""

from __future__ import annotations

from dancelm_tools import addon_core

_module = addon_core.load("output_paths")

check_output_file = _module.check_output_file
check_output_files = _module.check_output_files
check_run_folder = _module.check_run_folder
temporary_name = _module.temporary_name
write_via_temporary = _module.write_via_temporary

__all__ = [
    "check_output_file",
    "check_output_files",
    "check_run_folder",
    "temporary_name",
    "write_via_temporary",
]
