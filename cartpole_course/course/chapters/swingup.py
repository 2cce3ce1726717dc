"""The swing-up chapter: the rules its lab uses to judge the blog's printed numbers and claims.

* :func:`same_printed_digits`: our number, rounded as the source prints its own, against the printed text;
* :func:`tracks_speed`: the velocity-tracking claim (the speed reached, with the pole upright).

>>> same_printed_digits(-0.006458, "-0.00646"), same_printed_digits(2.58852, "2.589")
(True, True)
>>> same_printed_digits(2.58, "2.589")
False
>>> tracks_speed(0.99999, 0.001), tracks_speed(0.98, 0.001)
(True, False)
"""

from __future__ import annotations

__all__ = ["same_printed_digits", "tracks_speed"]


def same_printed_digits(ours: float, printed: str) -> bool:
    """Whether ``ours``, rounded to as many decimals as ``printed`` shows, reads exactly as ``printed``.

    Parameters
    ----------
    ours : float
        Our number.
    printed : str
        The source's number as it prints it, e.g. ``"-0.00646"`` (5 decimals) or ``"44.59"`` (2).
    """
    if not isinstance(printed, str) or "." not in printed:
        raise ValueError(f"printed must be a decimal number as text, such as '0.019', got {printed!r}")
    decimals = len(printed.split(".")[1])
    return f"{float(ours):.{decimals}f}" == printed


def tracks_speed(final_speed: float, final_theta: float, target: float = 1.0, tol: float = 0.01) -> bool:
    """Whether a run ends at the target speed (within ``tol``, m/s) with the pole upright (within ``tol``, rad)."""
    return bool(abs(final_speed - target) < tol and abs(final_theta) < tol)
