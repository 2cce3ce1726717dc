"""Keeping the prose honest about the data: frozen verdicts, and the code that decides them, shown.

A chapter's sentence often turns on one computed word ("meets", "misses",
"agrees"), with an explanation after it that was written for that word. If the
data changed, a glued word would flip and the explanation would not. There are
two honest ways to write such a sentence:

* **computed whole**: the cell builds the entire sentence, explanation
  included, for each outcome, and the prose glues that sentence;
* **frozen and tested**: the prose states the verdict in plain text, and a cell
  calls :func:`frozen` with the computed value and the value the prose states.
  If the data ever disagrees, the build stops with :class:`ProseOutOfDate`,
  naming the sentence to rewrite.

A frozen verdict suits a result loaded from ``results/`` or a computation
that is exact everywhere (a symbolic identity, a floating-point comparison
with a wide margin). A result of live training or search, which may differ on
another CPU, is computed whole instead.

:func:`show_source` prints a function's source in the chapter, so that the
reader sees the rule that decides a table or a verdict ("how this table is
computed") instead of trusting hidden code.

>>> frozen("goal met", 1 + 1 == 2, True)
True
>>> frozen("goal met", False, True)  # doctest: +IGNORE_EXCEPTION_DETAIL
Traceback (most recent call last):
...
prose.ProseOutOfDate: goal met: the text says True, but this build computes False.
"""

from __future__ import annotations

import inspect
import textwrap

__all__ = ["ProseOutOfDate", "frozen", "source_markdown", "show_source"]


class ProseOutOfDate(AssertionError):
    """The data of this build contradicts a verdict that the chapter's text states in plain words."""


def frozen(what: str, value, expected):
    """Check a verdict that the prose states in plain text; return ``value``.

    Parameters
    ----------
    what : str
        Which statement of the text this is, as a reader would find it
        ("the tree meets the 30 s goal").
    value
        What this build computes: a bool, a word, or a small tuple of them.
        numpy booleans and scalars compare by value.
    expected
        What the text says.

    Raises
    ------
    ProseOutOfDate
        When ``value != expected``: the sentence has to be rewritten.
    """
    if not what or not isinstance(what, str):
        raise ValueError("frozen() needs the statement it checks, as a non-empty string")
    same = value == expected
    try:
        same = bool(same)
    except (TypeError, ValueError):  # an array compared element-wise
        raise TypeError(f"{what}: frozen() compares single values, got {type(value).__name__}") from None
    if not same:
        raise ProseOutOfDate(f"{what}: the text says {expected!r}, but this build computes {value!r}. "
                             "Rewrite the sentence that states it (and the expected value in its cell).")
    return value


def source_markdown(*objects) -> str:
    """The source of functions or classes as one fenced Python block (Markdown)."""
    if not objects:
        raise ValueError("source_markdown() needs at least one function or class")
    parts = []
    for obj in objects:
        if not (inspect.isfunction(obj) or inspect.isclass(obj) or inspect.ismethod(obj)):
            raise TypeError(f"show_source() shows functions and classes, not {type(obj).__name__}")
        parts.append(textwrap.dedent(inspect.getsource(obj)).rstrip())
    return "```python\n" + "\n\n\n".join(parts) + "\n```"


def show_source(*objects):
    """Display the source of functions or classes in a chapter, as a highlighted code block.

    The block is the module's own text (``inspect.getsource``), so it cannot
    drift from the code that ran. Its module and name are in the caption line
    above the code.
    """
    from IPython.display import Markdown, display

    names = ", ".join(f"`{o.__module__}.{o.__qualname__}`" for o in objects) if objects else ""
    display(Markdown(f"From {names}:\n\n" + source_markdown(*objects)))
