"""Checkers for the exercise notebooks.

Each check cell of an exercise calls one of these with the student's function,
for example ``checks.riccati_step(my_riccati_step)``. A checker compares with
the package's reference implementation and either prints ``✓ Exercise N.M
passed.`` or raises :class:`CheckFailed` saying what was expected, what came
back and a hint.

Writing a checker
-----------------
A checker is a function of the student's function, in the module of its
chapter (listed in that module's ``__all__``), that

1. calls the student's code only through
   :func:`~cartpole_course.checks._core.call_student` (a stub becomes
   :class:`NotAttempted`, a crash a readable :class:`CheckFailed`);
2. declares with :func:`answers` the package functions that *are* the answer
   to its exercise, so that they can be blocked while the student's code runs::

       from ._block import answers

       @answers("cartpole_course.lqr.riccati_step")
       def riccati_step(fn):
           ...
           got = call_student(fn, V, Ts, Ta, Rs, Ra, exercise="4.2")
           K_ref, V_ref = _lqr.riccati_step(V, Ts, Ta, Rs, Ra)  # the checker itself may call it
           ...

   Give every function, class method (``"cartpole_course.rewards.SlideReward.step"``)
   or front-door helper a student could call instead of writing the answer.
   Do not list what the exercise tells the student to use (``linearize`` in
   Exercise 6.3, ``simulate`` in 5.3), nor what the checker hands to the
   student's function. Name a library function that would answer the exercise in one call, with the
   reason, in ``libraries=`` (``@answers("...", libraries={"scipy.stats.bootstrap": "this exercise asks you
   to write the resampling yourself"})``): it is blocked the same way, with that reason in its message; say
   in the exercise's text which libraries are allowed. Write ``@answers()``, with a comment, when the package
   holds no answer (a design exercise). tests/test_checks_blocking.py fails for
   a checker without the decorator, and for a declared name that does not
   exist; add a "cheat" that calls the declared answer to its table.

Blocking the course's own answer
--------------------------------
While blocking is on, every name a running checker declared raises
:class:`ReferenceBlocked` ("write this yourself; the course's version is not
available here") whenever the student's function calls it: in the module that
defines it, in every ``cartpole_course`` module that re-exports it, and in the
student's own namespace (``from cartpole_course import derivatives``). The
names are put back as soon as the student's function returns. The checker's
own calls, outside the student's function, are never blocked.

Blocking is on by default, in self-check as while grading (``python -m
cartpole_course.grade``), so the two agree; the course's own tests turn it off
with ``checks.set_blocking(False)`` or ``CARTPOLE_COURSE_BLOCK_REFERENCES=0``. :func:`blocked` is the context manager itself,
for other uses (``with blocked(["cartpole_course.physics.derivatives"]): ...``).

It stops the honest shortcut, not a determined cheat (a reference hidden in a
default argument or a closure is not found, and code in the same process can
undo anything).
"""

import ast as _ast
import importlib as _importlib
from pathlib import Path as _Path

from ._core import CheckFailed, NotAttempted
from ._block import BLOCKED_MESSAGE, ReferenceBlocked, answers, blocked, blocking_enabled, set_blocking

#: The checker modules, one per chapter, in the book's order. A checker module is
#: imported when one of its checkers is first used, so an exercise notebook loads
#: its own chapter's dependencies only (not torch for the LQR exercises, nor
#: cvxpy and sympy for the RL ones).
CHAPTER_MODULES = ("prerequisites", "eom", "linearisation", "lqr", "limits", "swingup", "lqr_trees", "rl",
                   "rewards", "actor_critic", "value_based", "comparison")


def _exports(module: str) -> list[str]:
    """The ``__all__`` of checks/<module>.py, read from its source without importing it."""
    tree = _ast.parse(_Path(__file__).with_name(f"{module}.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, _ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
            return list(_ast.literal_eval(node.value))
    raise ImportError(f"cartpole_course/checks/{module}.py has no literal __all__")


_WHERE = {name: module for module in CHAPTER_MODULES for name in _exports(module)}

__all__ = ["CheckFailed", "NotAttempted", "BLOCKED_MESSAGE", "ReferenceBlocked", "answers", "blocked",
           "blocking_enabled", "set_blocking", *_WHERE]


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(_importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
