"""The package's front door: lazy names resolve to the real objects, and a bare
``import cartpole_course`` stays light (no torch, cvxpy, sympy, python-control or
matplotlib), because every notebook kernel and worker process pays for it."""

import importlib
import pkgutil
import subprocess
import sys

import cartpole_course as cc

HEAVY = ("torch", "cvxpy", "sympy", "control", "matplotlib", "scipy.signal")


def test_import_is_light_and_registers_the_environment():
    code = ("import sys, cartpole_course, gymnasium; "
            f"print([m for m in {HEAVY!r} if m in sys.modules]); "
            "print(cartpole_course.ENV_ID in gymnasium.registry)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "[]", f"import cartpole_course loaded {out[0]}"
    assert out[1] == "True"


def test_every_exported_name_is_its_defining_object_after_every_submodule_is_imported():
    for info in pkgutil.iter_modules(cc.__path__):
        if info.name != "__main__":
            importlib.import_module(f"cartpole_course.{info.name}")
    for name in cc.__all__:
        value = getattr(cc, name)
        if name in cc._SUBMODULES:
            # the module at its new place (cartpole_course.control.lqr), and under its old name too
            assert value is sys.modules[f"cartpole_course.{cc._SUBMODULES[name]}"]
            assert value is importlib.import_module(f"cartpole_course.{name}")
        elif name in cc._LAZY:
            assert value is getattr(sys.modules[f"cartpole_course.{cc._LAZY[name]}"], name), name
        else:
            assert not isinstance(value, type(sys)), f"cartpole_course.{name} is a module, not the function"
    assert set(cc.__all__) <= set(dir(cc))


def test_an_unknown_name_is_an_attribute_error():
    import pytest

    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        cc.nonesuch  # noqa: B018


def test_checks_load_one_chapter_at_a_time_and_export_every_checker():
    code = ("import sys; from cartpole_course import checks; checks.riccati_step; "
            "print(sorted(m for m in ('torch', 'cvxpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]", f"the LQR checker loaded {out}"
    from cartpole_course import checks

    names = [n for m in checks.CHAPTER_MODULES for n in checks._exports(m)]
    assert len(names) == len(set(names)), "two checker modules export the same name"
    assert not set(names) & set(checks.CHAPTER_MODULES), "a checker is named like a checker module"
    for m in checks.CHAPTER_MODULES:
        module = importlib.import_module(f"cartpole_course.checks.{m}")
        assert list(module.__all__) == checks._exports(m)
        for n in module.__all__:
            assert getattr(checks, n) is getattr(module, n)
    on_disk = {i.name for i in pkgutil.iter_modules(checks.__path__) if not i.name.startswith("_")}
    assert on_disk == set(checks.CHAPTER_MODULES), "add the new checker module to checks.CHAPTER_MODULES"


def test_the_old_module_paths_are_the_moved_modules():
    """Every module that moved into a subpackage is served under its old name as the same object."""
    from cartpole_course import _aliases

    for old, new in _aliases.MOVED.items():
        assert importlib.import_module(f"cartpole_course.{old}") is importlib.import_module(f"cartpole_course.{new}")
    import cartpole_course.checks.swingup as a
    import cartpole_course.course.checks.swingup as b

    assert a is b and a.__spec__.name == "cartpole_course.course.checks.swingup"
    from cartpole_course.lqr_trees_build import build_tree
    from cartpole_course.lqr_trees import build_tree as b2

    assert build_tree is b2


def test_an_old_command_runs_the_moved_module():
    import subprocess

    out = subprocess.run([sys.executable, "-m", "cartpole_course.grade", "--help"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "usage: python -m cartpole_course.grade" in out.stdout


def test_the_stored_studies_old_command_still_runs():
    """results/*/summary.json records `python -m cartpole_course.experiments NAME --full`: it still runs."""
    import subprocess

    import cartpole_course.experiments._study as old
    import cartpole_course.studies._study as new

    assert old is new
    out = subprocess.run([sys.executable, "-m", "cartpole_course.experiments", "--list"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and "lqr_learning" in out.stdout and "full:" in out.stdout
