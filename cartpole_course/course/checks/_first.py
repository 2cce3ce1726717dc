"""Predictions count on the first answer.

A prediction is worth something only before the student has seen the result.
A checker of a prediction calls :func:`first_answer` with the student's answer:

* the first time, the answer is recorded: in this kernel, and in the notebook
  itself, as an output of the check cell whose metadata holds it
  (``metadata["cartpole_course_first_answer"]``), so that it is saved with the
  notebook and read back when the kernel restarts (Jupyter's server tells the
  kernel which notebook it runs, ``JPY_SESSION_NAME``);
* every later time, the checker judges the *recorded* answer and says
  "already answered", with the student's own first answer (never the truth).

The grader (:mod:`cartpole_course.grade`) reads the recorded answers from the
submitted notebook before it runs it (:func:`recorded_in`) and hands them to
the grading kernel (:func:`use_recorded`), so the gradebook judges the first
answer too. An answer never recorded (a notebook run outside Jupyter, or whose
outputs were cleared) is judged as given; the record is a guard against
resubmitting, not against a student who deletes it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["KEY", "already_answered", "first_answer", "judge_first", "recorded_in", "use_recorded", "forget"]

#: The output metadata key that holds a recorded first answer.
KEY = "cartpole_course_first_answer"

_RECORDED: dict[str, object] = {}
_LOADED = False
_GRADER = False  # set by use_recorded(): judge the grader's record even outside a kernel


def _plain(value):
    """The answer as JSON values (numpy scalars and arrays, tuples and sets made plain), for recording."""
    try:
        import numpy as np

        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted(_plain(v) for v in value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


def recorded_in(nb) -> dict:
    """The first answers recorded in a notebook (a dict or nbformat node): ``{exercise: answer}``."""
    out = {}
    for cell in nb.get("cells", []):
        for output in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            entry = output.get("metadata", {}).get(KEY)
            if isinstance(entry, dict) and "exercise" in entry and entry["exercise"] not in out:
                out[str(entry["exercise"])] = entry.get("answer")
    return out


def _load_from_notebook() -> None:
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    name = os.environ.get("JPY_SESSION_NAME", "")
    path = Path(name) if name else None
    if path is None or path.suffix != ".ipynb" or not path.is_file():
        return
    try:
        nb = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    for exercise, answer in recorded_in(nb).items():
        _RECORDED.setdefault(exercise, answer)


def use_recorded(answers: dict) -> None:
    """Judge these first answers (the grader's, read from a submitted notebook) instead of any in this kernel."""
    global _LOADED, _GRADER
    _RECORDED.clear()
    _RECORDED.update({str(k): v for k, v in dict(answers).items()})
    _LOADED = _GRADER = True


def forget() -> None:
    """Forget every recorded answer in this kernel (the course's tests; a teacher resetting a notebook)."""
    global _LOADED, _GRADER
    _RECORDED.clear()
    _LOADED = _GRADER = False


def first_answer(exercise: str, answer) -> tuple[object, bool]:
    """``(the answer to judge, whether this is a resubmission)`` for a prediction.

    The first call for ``exercise`` records ``answer`` (see the module's
    docstring) and returns it. Later calls return the recorded answer, and
    True when the new answer differs from it.
    """
    plain = _plain(answer)
    try:
        from IPython import get_ipython
        from IPython.display import display
    except ImportError:  # pragma: no cover
        get_ipython = display = None
    in_kernel = get_ipython is not None and get_ipython() is not None
    if not (in_kernel or _GRADER):
        return plain, False  # a plain Python call (a script, the course's tests): nothing to record into
    _load_from_notebook()
    if exercise in _RECORDED:
        first = _RECORDED[exercise]
        return first, first != plain
    _RECORDED[exercise] = plain
    if in_kernel:
        display({"text/plain": f"Exercise {exercise}: your first answer is recorded. A prediction counts "
                               "on its first answer; a later one is not graded."},
                raw=True, metadata={KEY: {"exercise": exercise, "answer": plain}})
    return plain, False


def already_answered(exercise: str, first) -> str:
    """The line a checker prints before judging a recorded first answer that differs from the new one."""
    return (f"Exercise {exercise} was already answered: a prediction counts on its first answer, which is "
            f"judged below (yours was {first!r}).")


def judge_first(exercise: str, answer):
    """The answer a prediction's checker judges: the first one recorded (saying so when it differs)."""
    first, again = first_answer(exercise, answer)
    if again:
        print(already_answered(exercise, first))
    return first
