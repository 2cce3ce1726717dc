"""Blocking the course's own answer while a student's function runs.

Each checker declares, with :func:`answers`, the package functions that *are*
the answer to its exercise (for Exercise 4.2, ``cartpole_course.lqr.riccati_step``).
When blocking is on (the default, in self-check as while grading; see
:func:`set_blocking` for how to turn it off),
:func:`~cartpole_course.checks._core.call_student` runs
the student's function inside :func:`blocked`, where each declared name raises
:class:`ReferenceBlocked` ("write this yourself; the course's version is not
available here").

A name is replaced wherever it is bound to the same object: in the module that
defines it, in every ``cartpole_course`` module that re-exports it (the front
door ``cartpole_course.derivatives``, say), and in the student's own namespace
(the function's ``__globals__``, the notebook's, where ``from cartpole_course
import derivatives`` put it). Everything is put back on the way out, even after
an interrupt. A class attribute can be blocked too: ``"...rewards.SlideReward.step"``.

A checker may also block a *library's* function, where the exercise asks the
student to do what that function does (``answers(...,
libraries={"scipy.stats.bootstrap": "this exercise asks you to write the
resampling yourself"})``). Such a name raises :class:`ReferenceBlocked` with
its reason ("... so scipy.stats.bootstrap is not available here") in the
library's module, in every other module outside ``cartpole_course`` that binds
the same object (``scipy.stats._resampling.bootstrap``), and in the student's
namespace; the package's own modules keep their bindings, so the package code
an exercise hands out keeps working. A library that is not imported yet is not
imported for this (scipy.signal and python-control take seconds): if the
student's function imports it, the name is blocked as soon as the import
returns, and every binding of a stand-in made meanwhile is put back at the end.

This catches the honest shortcut, not a determined cheat: a reference kept in
a default argument, a closure or a container is not found, and code in the
same process can undo anything. Grading is no sandbox (see README.md).
"""

from __future__ import annotations

import builtins
import contextlib
import contextvars
import functools
import importlib
import os
import sys
import types
from typing import Callable, Iterable, Mapping

from ._errors import CheckFailed

__all__ = ["ReferenceBlocked", "BLOCKED_MESSAGE", "answers", "blocked", "set_blocking", "blocking_enabled",
           "resolve", "blocked_message"]

BLOCKED_MESSAGE = "write this yourself; the course's version is not available here"
#: The reason of a blocked library name declared without one (see :func:`answers`).
LIBRARY_REASON = "this exercise asks you to write this step yourself"
_ENV = "CARTPOLE_COURSE_BLOCK_REFERENCES"
_MISSING = object()

_OFF = ("0", "false", "no", "off")


def _from_environment() -> bool:
    """On unless ``CARTPOLE_COURSE_BLOCK_REFERENCES`` says 0, false, no or off (any case)."""
    return os.environ.get(_ENV, "").strip().lower() not in _OFF


_enabled = _from_environment()
#: The answers of the checker that is running now (set by :func:`answers`): the package's, then the libraries'.
_current: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar("cartpole_course_answers", default=())
#: Why each library name of the running checker is blocked (set by :func:`answers`).
_reasons: contextvars.ContextVar[Mapping[str, str]] = contextvars.ContextVar("cartpole_course_reasons", default={})
#: The blocked names that were called during the current :func:`blocked` (even if the student caught the error).
_tripped: contextvars.ContextVar[list | None] = contextvars.ContextVar("cartpole_course_tripped", default=None)


class ReferenceBlocked(CheckFailed):
    """The student's function called the course's own answer to the exercise."""


def set_blocking(enabled: bool = True) -> None:
    """Turn blocking on or off for every later check.

    Blocking is on by default, in a student's self-check as in the grader
    (which turns it on again in every graded notebook), so that a function
    that calls the course's own answer fails at once, with the message the
    gradebook will show, instead of passing at home. Two explicit switches
    turn it off, for the course's own tests that must see a call to the
    package's answer pass (tests/test_checks_blocking.py proves each "cheat"
    really answers its exercise that way):

    * ``checks.set_blocking(False)`` in the process (restore it afterwards);
    * the environment variable ``CARTPOLE_COURSE_BLOCK_REFERENCES=0`` (or
      ``false``, ``no``, ``off``), read once when the package is imported.
      Unset, empty or any other value means on.
    """
    global _enabled
    _enabled = bool(enabled)


def blocking_enabled() -> bool:
    """Whether checks run the student's function with the course's answers blocked."""
    return _enabled


def resolve(path: str):
    """``(owner, attribute, object)`` of a dotted path such as ``"cartpole_course.lqr.riccati_step"``.

    The longest importable prefix is the module; the rest is looked up with
    getattr (so ``"cartpole_course.rewards.SlideReward.step"`` names a method).
    Raises ValueError naming the path if it does not resolve.
    """
    parts = path.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            owner = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:-1]:
                owner = getattr(owner, name)
            return owner, parts[-1], getattr(owner, parts[-1])
        except AttributeError:
            break
    raise ValueError(f"the blocked answer {path!r} does not exist: name a function as "
                     "'cartpole_course.module.function' (or 'cartpole_course.module.Class.method')")


def _is_package(path: str) -> bool:
    return path == "cartpole_course" or path.startswith("cartpole_course.")


def blocked_message(path: str, exercise: str | None = None, reason: str | None = None) -> str:
    """The message of :class:`ReferenceBlocked` for a call of ``path``.

    For the package's own answer it says :data:`BLOCKED_MESSAGE`; for a
    library's function it gives ``reason`` (why the exercise wants it written
    by hand) and says that ``path`` "is not available here".
    """
    which = f"Exercise {exercise}: y" if exercise else "Y"
    if _is_package(path):
        return (f"{which}our function called {path}, the course's own answer to this exercise: "
                f"{BLOCKED_MESSAGE}. Hint: build it from the tools the exercise names (numpy, scipy, "
                "sympy, torch) and the functions you wrote yourself.")
    reason = (reason or LIBRARY_REASON).strip().rstrip(".")
    return (f"{which}our function called {path}. {reason[:1].upper()}{reason[1:]}, so {path} is not "
            "available here. Hint: the exercise's text says which libraries you may use.")


def _blocker(path: str, exercise: str | None, reason: str | None = None):
    message = blocked_message(path, exercise, reason)

    def blocked_reference(*args, **kwargs):
        seen = _tripped.get()
        if seen is not None:
            seen.append(path)
        raise ReferenceBlocked(message)

    blocked_reference.__name__ = path.rsplit(".", 1)[-1]
    blocked_reference.__qualname__ = f"blocked({path})"
    blocked_reference.__cartpole_course_blocked__ = path
    return blocked_reference


def _loaded(path: str):
    """``(owner, attribute, object)`` of a library path, from the modules imported so far, or None.

    Imports nothing, and triggers no lazy loading (a module's ``__getattr__``):
    the longest prefix of ``path`` in ``sys.modules`` is the module, and the
    rest is read from its namespace (then, for a class, with getattr).
    """
    parts = path.split(".")
    for i in range(len(parts) - 1, 0, -1):
        owner = sys.modules.get(".".join(parts[:i]))
        if owner is None:
            continue
        for name in parts[i:-1]:
            owner = _attribute(owner, name)
            if owner is _MISSING:
                return None
        value = _attribute(owner, parts[-1])
        return None if value is _MISSING else (owner, parts[-1], value)
    return None


def _attribute(owner, name):
    if isinstance(owner, types.ModuleType):
        return vars(owner).get(name, _MISSING)
    return getattr(owner, name, _MISSING)


# (id(original), id(owner)) -> (original, number of modules loaded, [(module, name), ...]).
# A checker may call the student's function hundreds of times, each call inside
# its own block; scanning every module's namespace each time cost seconds. The
# scan is redone when a module has been imported since, or when a cached place
# no longer holds the original.
_REEXPORTS: dict = {}


def _reexports(original, owner, package: bool = True) -> list:
    """Every (module, name) other than ``owner`` bound to ``original``.

    For the package's answer (``package``) the modules are those of
    ``cartpole_course``; for a library's function, every other module (the
    library's private modules, another library that imported it by name).
    """
    key = (id(original), id(owner), package)
    hit = _REEXPORTS.get(key)
    if hit is not None and hit[0] is original and hit[1] == len(sys.modules) and all(
            vars(module).get(name) is original for module, name in hit[2]):
        return hit[2]
    places, seen = [], set()
    for name, module in list(sys.modules.items()):
        if module is None or module is owner or _is_package(name) is not package:
            continue
        if id(module) in seen:  # a moved module is in sys.modules under its old name too (_aliases)
            continue
        seen.add(id(module))
        try:
            namespace = vars(module)
        except TypeError:
            continue
        for k, value in list(namespace.items()):
            if value is original:
                places.append((module, k))
    _REEXPORTS[key] = (original, len(sys.modules), places)
    return places


def _sweep(stand_ins: dict, namespaces) -> None:
    """Put the original back wherever a stand-in was bound meanwhile (a module imported during the block)."""
    for module in list(sys.modules.values()):
        try:
            namespace = vars(module)
        except TypeError:
            continue
        for k, value in list(namespace.items()):
            if id(value) in stand_ins and stand_ins[id(value)][0] is value:
                try:
                    setattr(module, k, stand_ins[id(value)][1])
                except (AttributeError, TypeError):
                    pass
    for ns in namespaces:
        for k, value in list(ns.items()):
            if id(value) in stand_ins and stand_ins[id(value)][0] is value:
                ns[k] = stand_ins[id(value)][1]


@contextlib.contextmanager
def _watching_imports(after):
    """Call ``after()`` each time an import (``import``, ``importlib.import_module``) returns."""
    real_import, real_import_module = builtins.__import__, importlib.import_module

    def watched_import(*args, **kwargs):
        module = real_import(*args, **kwargs)
        after()
        return module

    def watched_import_module(*args, **kwargs):
        module = real_import_module(*args, **kwargs)
        after()
        return module

    builtins.__import__, importlib.import_module = watched_import, watched_import_module
    try:
        yield
    finally:
        builtins.__import__, importlib.import_module = real_import, real_import_module


@contextlib.contextmanager
def blocked(paths: Iterable[str], namespaces: Iterable[dict] = (), exercise: str | None = None,
            reasons: Mapping[str, str] | None = None):
    """Within the block, each of ``paths`` raises :class:`ReferenceBlocked` when called.

    Parameters
    ----------
    paths : iterable of str
        Dotted paths of the package's answers (see :func:`resolve`), or of a
        library's functions (``"scipy.stats.bootstrap"``, ``"torch.Tensor.backward"``).
    namespaces : iterable of dict
        More namespaces to clean, e.g. the student's function's ``__globals__``.
    exercise : str, optional
        Named in the message ("Exercise 4.2: ...").
    reasons : mapping of str to str, optional
        Why a library path is blocked, shown in its message (see :func:`blocked_message`).

    Yields
    ------
    list of str
        The blocked paths that were called inside the block (an exception the
        student caught still counts).
    """
    namespaces = list(namespaces)
    reasons = dict(reasons or {})
    saved: list[tuple[object, str, object, bool]] = []  # (where, name, original, is_dict)
    stand_ins: dict[int, tuple] = {}  # id(stand-in) -> (stand-in, original)
    pending: list[str] = []           # library paths whose module is not imported (yet)
    called: list[str] = []
    modules_before = len(sys.modules)
    token = _tripped.set(called)

    def block(path, owner, attr, original):
        stand_in = _blocker(path, exercise, reasons.get(path))
        stand_ins[id(stand_in)] = (stand_in, original)
        places = [(owner, attr), *_reexports(original, owner, package=_is_package(path))]
        for where, key in places:
            # a class keeps its raw attribute (a staticmethod stays one); a missing one is deleted again
            before = vars(where).get(key, _MISSING) if isinstance(where, type) else getattr(where, key)
            try:
                setattr(where, key, stand_in)
            except (AttributeError, TypeError):  # a library's read-only namespace: leave it
                continue
            saved.append((where, key, before, False))
        for ns in namespaces:
            for key, value in list(ns.items()):
                if value is original:
                    saved.append((ns, key, value, True))
                    ns[key] = stand_in

    def block_pending():
        for path in list(pending):
            found = _loaded(path)
            if found is not None:
                pending.remove(path)
                block(path, *found)

    try:
        for path in paths:
            found = resolve(path) if _is_package(path) else _loaded(path)
            if found is None:
                pending.append(path)
            else:
                block(path, *found)
        with _watching_imports(block_pending) if pending else contextlib.nullcontext():
            yield called
    finally:
        for where, key, original, is_dict in reversed(saved):
            if is_dict:
                where[key] = original
            elif original is _MISSING:
                delattr(where, key)
            else:
                setattr(where, key, original)
        if len(sys.modules) != modules_before and stand_ins:
            _sweep(stand_ins, namespaces)
        _tripped.reset(token)


def answers(*paths: str, libraries: Mapping[str, str] | None = None) -> Callable:
    """Declare the package functions that answer a checker's exercise, and the library functions it rules out.

    ::

        @answers("cartpole_course.lqr.riccati_step")
        def riccati_step(fn): ...

        @answers("cartpole_course.rl.stats.bootstrap_diff_ci",
                 libraries={"scipy.stats.bootstrap": "this exercise asks you to write the resampling yourself"})
        def bootstrap_diff_ci(fn): ...

    ``@answers()`` with no path says that the package exports no answer (a
    design exercise, say). ``libraries`` maps a library's function (or class
    method, ``"torch.Tensor.backward"``) to the reason the exercise wants it
    written by hand; the student sees "<reason>, so <path> is not available
    here". The decorated checker keeps its name and docstring and gains the
    attributes ``answers`` (the tuple of the package's paths) and
    ``libraries`` (a dict of the library paths and their reasons); while it
    runs, :func:`~cartpole_course.checks._core.call_student` blocks all of
    them if blocking is on.
    """
    for p in paths:
        if not isinstance(p, str) or "." not in p:
            raise TypeError(f"answers() takes dotted paths such as 'cartpole_course.lqr.riccati_step', got {p!r}")
    libraries = dict(libraries or {})
    for p, why in libraries.items():
        if not isinstance(p, str) or "." not in p or _is_package(p):
            raise TypeError(f"answers(libraries=...) takes a library's dotted paths such as 'scipy.stats.bootstrap' "
                            f"(the package's own go before it), got {p!r}")
        if not isinstance(why, str) or not why.strip():
            raise TypeError(f"answers(libraries=...): say why {p} is blocked, got {why!r}")
    everything = tuple(paths) + tuple(libraries)

    def decorate(checker):
        @functools.wraps(checker)
        def run(fn, *args, **kwargs):
            token = _current.set(everything)
            token_reasons = _reasons.set(libraries)
            try:
                return checker(fn, *args, **kwargs)
            finally:
                _reasons.reset(token_reasons)
                _current.reset(token)

        run.answers = tuple(paths)
        run.libraries = dict(libraries)
        return run

    return decorate


def current_answers() -> tuple[str, ...]:
    """The names declared by the checker that is running, the package's and the libraries' (empty outside one)."""
    return _current.get()


def current_reasons() -> dict[str, str]:
    """Why each library name of the running checker is blocked (empty outside one)."""
    return dict(_reasons.get())
