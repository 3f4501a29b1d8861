"""The add-on's one module list (addon/dancelm/__init__.py): it names every module of the
add-on once, each after the add-on modules it imports (the order a reload follows), in
plain Python the package imports the core only, and a reload runs each module again."""

import ast
import os
import subprocess
import sys

from dancelm_tools import REPO

ADDON = os.path.join(REPO, "addon", "dancelm")


def module_list(name: str) -> tuple:
    tree = ast.parse(open(os.path.join(ADDON, "__init__.py"), encoding="utf-8").read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) == name:
            return ast.literal_eval(node.value)
    raise AssertionError(f"no {name} in addon/dancelm/__init__.py")


def addon_modules() -> set:
    """Every module file of the add-on, as the list names it (core.mapping, job, ...)."""
    found = set()
    for folder, prefix in ((ADDON, ""), (os.path.join(ADDON, "core"), "core.")):
        for f in os.listdir(folder):
            if f.endswith(".py") and f != "__init__.py":
                found.add(prefix + f[:-3])
    return found


def imported_addon_modules(name: str, known: set) -> set:
    """The add-on modules that module `name` imports (relative imports), at any depth."""
    path = os.path.join(ADDON, *name.split(".")) + ".py"
    package = name.rpartition(".")[0]  # "core" or ""
    out = set()
    for node in ast.walk(ast.parse(open(path, encoding="utf-8").read())):
        if not isinstance(node, ast.ImportFrom) or not node.level:
            continue
        parts = package.split(".") if package else []
        parts = parts[: len(parts) - (node.level - 1)]  # from ..x: one package up
        stem = ".".join(parts + (node.module.split(".") if node.module else []))
        if stem in known:
            out.add(stem)
        for alias in node.names:
            candidate = f"{stem}.{alias.name}" if stem else alias.name
            if candidate in known:
                out.add(candidate)
    return out - {name}


def test_the_list_names_every_module_once():
    listed = module_list("CORE_MODULES") + module_list("BLENDER_MODULES")
    assert len(listed) == len(set(listed)), "a module is listed twice"
    assert set(listed) == addon_modules()
    assert all(m.startswith("core.") for m in module_list("CORE_MODULES"))
    assert not any(m.startswith("core.") for m in module_list("BLENDER_MODULES"))


def test_each_module_comes_after_the_modules_it_imports():
    listed = module_list("CORE_MODULES") + module_list("BLENDER_MODULES")
    position = {m: i for i, m in enumerate(listed)}
    late = [
        (m, dep)
        for m in listed
        for dep in imported_addon_modules(m, set(listed))
        if position[dep] > position[m]
    ]
    assert late == [], "imported before it is listed (module, import)"


def test_plain_python_imports_the_core_and_names_it_on_the_package():
    code = (
        "import sys, dancelm\n"
        "assert dancelm.bpy is None\n"
        "assert dancelm.mapping is sys.modules['dancelm.core.mapping']\n"
        "assert 'dancelm.job' not in sys.modules\n"
        "print(sorted(m for m in sys.modules if m.startswith('dancelm.core.')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": os.path.join(REPO, "addon") + os.pathsep
             + os.environ.get("PYTHONPATH", "")},
        capture_output=True,
        text=True,
        timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert ast.literal_eval(out.stdout) == sorted(
        "dancelm." + m for m in module_list("CORE_MODULES")
    )


def test_a_reload_runs_every_listed_module_again_in_order():
    code = (
        "import importlib, sys, dancelm\n"
        "old = {m: sys.modules['dancelm.' + m] for m in dancelm.CORE_MODULES}\n"
        "for module in old.values():\n"
        "    module.__doc__ = 'stale'  # its docstring again once the module runs again\n"
        "importlib.reload(dancelm)\n"
        "assert all(m.__doc__ != 'stale' for m in old.values()), [\n"
        "    n for n, m in old.items() if m.__doc__ == 'stale']\n"
        "assert dancelm.mapping is sys.modules['dancelm.core.mapping']\n"
        "print('reloaded')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": os.path.join(REPO, "addon") + os.pathsep
             + os.environ.get("PYTHONPATH", "")},
        capture_output=True,
        text=True,
        timeout=60,
    )  # fmt: skip
    assert out.returncode == 0 and out.stdout.strip() == "reloaded", out.stderr
