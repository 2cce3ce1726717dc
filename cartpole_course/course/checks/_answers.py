"""Answers typed into a chapter: the checked answer cells of the in-text exercises (2.A, 4.B, ...).

An in-text exercise with a numeric or short answer has a cell such as
``checks.fall_time_prediction(my_answer)``. The answer may be the value itself
or a function of no arguments that returns it (the exercise notebooks' style);
``None`` or ``...`` means "not answered yet" and is reported as
:class:`NotAttempted`, like a stub.
"""

from __future__ import annotations

import math

import numpy as np

from ._core import CheckFailed, NotAttempted, call_student

__all__ = ["answer_value", "answer_number", "answer_numbers", "answer_word", "expect_close"]


def answer_value(answer, exercise: str):
    """The student's answer: ``answer()`` if it is callable, else ``answer``; None/... is not attempted."""
    value = call_student(answer, exercise=exercise) if callable(answer) else answer
    if value is None or value is Ellipsis:
        raise NotAttempted(
            f"Exercise {exercise} is not done yet: put your answer in place of None (or ...) and run the cell again."
        )
    return value


def answer_number(answer, exercise: str, what: str, hint: str) -> float:
    """One real number, or a CheckFailed naming the exercise."""
    value = answer_value(answer, exercise)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {exercise}: {what} should be a number, got {value!r}. Hint: {hint}") from None
    if arr.size != 1 or not np.isfinite(arr).all():
        raise CheckFailed(f"Exercise {exercise}: {what} should be one finite number, got {value!r}. Hint: {hint}")
    return float(arr.reshape(()))


def answer_numbers(answer, n: int, exercise: str, what: str, hint: str) -> np.ndarray:
    """Exactly ``n`` real numbers (a tuple, list or array), or a CheckFailed."""
    value = answer_value(answer, exercise)
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {exercise}: {what} should be {n} numbers, got {value!r}. Hint: {hint}") from None
    if arr.size != n or not np.isfinite(arr).all():
        raise CheckFailed(f"Exercise {exercise}: {what} should be {n} finite numbers, got {value!r}. Hint: {hint}")
    return arr


def answer_word(answer, exercise: str, choices, what: str, hint: str) -> str:
    """One of ``choices`` (compared in lower case), or a CheckFailed listing them."""
    value = answer_value(answer, exercise)
    word = str(value).strip().lower()
    if word not in choices:
        raise CheckFailed(
            f"Exercise {exercise}: {what} should be one of {sorted(choices)}, got {value!r}. Hint: {hint}"
        )
    return word


def expect_close(got: float, expected: float, exercise: str, what: str, hint: str, rtol: float = 1e-3,
                 atol: float = 0.0, traps=()) -> None:
    """Nothing if ``got`` is close to ``expected``; else a CheckFailed "``what`` is not ``got``".

    ``traps`` lists ``(value, extra_hint)`` for the usual wrong answers: the
    extra hint of the first one ``got`` is close to is put before ``hint``.
    """
    close = lambda a, b: math.isclose(a, b, rel_tol=rtol, abs_tol=atol)  # noqa: E731
    if close(got, expected):
        return
    for value, extra in traps:
        if close(got, value):
            hint = extra + hint
            break
    raise CheckFailed(f"Exercise {exercise}: {what} is not {got:.4g}. Hint: {hint}")
