"""What each contestant costs: compute per decision, and the lines of code of its algorithm file.

:func:`decision_time` times one decision for one state, the latency a robot
at 50 Hz cares about, as the median of several calls (timings depend on the
machine and its load: the chapter prints stored ones and never quotes them in
the prose). :func:`lines_of_code` counts the lines of a package file that are
neither blank, nor comments, nor docstrings.
"""

from __future__ import annotations

import ast
import io
import time
import tokenize
from pathlib import Path

import numpy as np

__all__ = ["PACKAGE", "decision_time", "lines_of_code", "single_member"]

#: The package's folder (algorithm files are given relative to it).
PACKAGE = Path(__file__).resolve().parents[1]


def lines_of_code(path) -> int:
    """Lines of ``path`` (absolute, or relative to the package) holding code: not blank, comment or docstring.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the file is not Python source (binary data, or text that does not parse).
    """
    p = Path(path)
    if not p.is_absolute():
        p = PACKAGE / p
    try:
        source = p.read_text(encoding="utf-8")
        tree = ast.parse(source)
    except (UnicodeDecodeError, SyntaxError) as exc:
        raise ValueError(f"lines_of_code: {p}: expected a Python source file, but found "
                         f"{'binary data' if isinstance(exc, UnicodeDecodeError) else 'text that is not Python'} "
                         f"({type(exc).__name__}: {exc})") from None
    doc_lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
                    and isinstance(body[0].value.value, str):
                doc_lines.update(range(body[0].lineno, body[0].end_lineno + 1))
        if isinstance(node, ast.Expr) and isinstance(getattr(node, "value", None), ast.Constant) \
                and isinstance(node.value.value, str):  # attribute docstrings of dataclass fields
            doc_lines.update(range(node.lineno, node.end_lineno + 1))
    code_lines = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                        tokenize.ENDMARKER, tokenize.ENCODING):
            continue
        code_lines.update(range(tok.start[0], tok.end[0] + 1))
    return len(code_lines - doc_lines)


def single_member(contestant):
    """The contestant with its first member only (one trained seed), for timing one policy."""
    from dataclasses import replace

    from .protocol import ActionPolicy, GainsPolicy

    pol = contestant.policy
    if contestant.members == 1:
        return contestant
    if isinstance(pol, ActionPolicy):
        return replace(contestant, policy=ActionPolicy(pol.policies[:1], pol.task, pol.greedy))
    if isinstance(pol, GainsPolicy):
        return replace(contestant, policy=GainsPolicy(pol.gains[:1]))
    raise TypeError(f"cannot take one member of a {type(pol).__name__}")


def decision_time(contestant, state=None, repeats: int = 20) -> float:
    """Median wall time (µs) of one decision of one member for one state (the first step of an episode).

    Parameters
    ----------
    contestant : Contestant
    state : array_like, shape (4,), optional
        Default ``[0, 0, 0.05, 0]``.
    repeats : int
        Calls timed (each after ``reset(1)``; a stateful contestant decides at its first step).
    """
    contestant = single_member(contestant)
    s = np.array([0.0, 0.0, 0.05, 0.0]) if state is None else np.asarray(state, dtype=float)
    batch = np.repeat(s[None, None], contestant.members, axis=0)
    u, active = np.array([0.5]), np.ones((contestant.members, 1), dtype=bool)
    times = []
    for _ in range(int(repeats)):
        contestant.reset(1)
        start = time.perf_counter()
        contestant.decide(batch, u, active)
        times.append(time.perf_counter() - start)
    return 1e6 * float(np.median(times))
