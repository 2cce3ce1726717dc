"""What every checker shares: calling the student's code, and failing helpfully."""

from __future__ import annotations

import numpy as np

__all__ = ["CheckFailed", "NotAttempted", "call_student", "passed", "compare_arrays"]


from ._errors import CheckFailed, NotAttempted


def call_student(fn, *args, exercise: str, **kwargs):
    """Call the student's function; turn a stub or a crash into a readable failure."""
    if not callable(fn):
        raise CheckFailed(
            f"Exercise {exercise}: expected a function, got {type(fn).__name__}. "
            "Pass the function itself (no parentheses)."
        )
    from . import _block

    paths = _block.current_answers() if _block.blocking_enabled() else ()
    try:
        if not paths:
            return fn(*args, **kwargs)
        reasons = _block.current_reasons()
        with _block.blocked(paths, _student_namespaces(fn), exercise, reasons) as called:
            result = fn(*args, **kwargs)
        if called and called[0].startswith("cartpole_course."):  # the student caught the ReferenceBlocked
            raise _block.ReferenceBlocked(
                f"Exercise {exercise}: your function called {called[0]}, the course's own answer to this "
                f"exercise: {_block.BLOCKED_MESSAGE}. Hint: build it from the tools the exercise names.")
        if called:  # the same for a library's function
            raise _block.ReferenceBlocked(_block.blocked_message(called[0], exercise, reasons.get(called[0])))
        return result
    except NotImplementedError as exc:
        raise NotAttempted(
            f"Exercise {exercise} is not done yet: your function still raises "
            f"NotImplementedError({exc}). Replace the `raise` line with your code."
        ) from None
    except CheckFailed:
        raise
    except Exception as exc:  # the student's code crashed: show it plainly
        raise CheckFailed(
            f"Exercise {exercise}: your function raised {type(exc).__name__}: {exc}"
        ) from exc


def _student_namespaces(fn) -> list[dict]:
    """The global namespaces of the student's code: the function's (or the callable's class's)."""
    out = []
    for f in (fn, getattr(fn, "__func__", None), getattr(fn, "__call__", None)):
        g = getattr(f, "__globals__", None) or getattr(getattr(f, "__func__", None), "__globals__", None)
        if isinstance(g, dict) and all(g is not o for o in out):
            out.append(g)
    return out


def passed(exercise: str, detail: str = "") -> None:
    """Print the success message of a check.

    It returns None, so that a check cell shows the message once (printed), not
    a second time as the cell's value.
    """
    print(f"✓ Exercise {exercise} passed." + (f" {detail}" if detail else ""))


def compare_arrays(got, expected, *, exercise: str, what: str, hint: str,
                   rtol: float = 1e-6, atol: float = 1e-9) -> np.ndarray:
    """Fail with a readable message unless ``got`` matches ``expected``."""
    expected = np.asarray(expected, dtype=float)
    try:
        got_arr = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(
            f"Exercise {exercise}: {what} should be numbers, got {got!r}. Hint: {hint}"
        ) from None
    if got_arr.shape != expected.shape:
        raise CheckFailed(
            f"Exercise {exercise}: {what} should have shape {expected.shape}, "
            f"got shape {got_arr.shape}. Hint: {hint}"
        )
    if not np.allclose(got_arr, expected, rtol=rtol, atol=atol):
        with np.printoptions(precision=5, suppress=True):
            raise CheckFailed(
                f"Exercise {exercise}: {what} is not right.\n"
                f"  expected: {expected}\n  got:      {got_arr}\nHint: {hint}"
            )
    return got_arr
