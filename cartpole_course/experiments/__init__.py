"""Full-size reproductions of the reports' studies, one command each.

The book's chapters run stated smaller budgets so that the whole build fits on a
2-core laptop; the full sizes run from here, for example::

    python -m cartpole_course.experiments --list
    python -m cartpole_course.experiments slide --full

Each study lives in a module of this package that defines ``STUDIES``, a dict
from the study's name to a function ``run(full: bool, out: pathlib.Path) -> dict``
that writes its results (JSON and figures) under ``out`` and returns a summary.
"""

from __future__ import annotations

import importlib
import pkgutil

__all__ = ["studies"]


def studies() -> dict:
    """Every study of every module in this package, by name."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for name, fn in getattr(module, "STUDIES", {}).items():
            if name in found:
                raise RuntimeError(f"study {name!r} is defined twice")
            found[name] = fn
    return found
