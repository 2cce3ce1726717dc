"""The actuator-limits chapter: the rules its lab uses to judge the blog's claims.

Each function decides one kind of verdict of the lab's table, so that the chapter
can show the rule (:func:`cartpole_course.chapters.prose.show_source`) instead of
an expression hidden in a cell:

* :func:`within_reading`: a number the blog prints, read to half of its last digit;
* :func:`tips_over`: a pole that ends leaning and still falling;
* :func:`much_smaller`: "much smaller", read as at least a factor.

>>> within_reading(7.8, 8.0), within_reading(8.6, 8.0)
(True, False)
>>> tips_over([0.0, 0.3, 0.5]), tips_over([0.0, 0.5, 0.3])
(True, False)
>>> much_smaller(8.0, 2.9)
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["much_smaller", "tips_over", "within_reading"]


def within_reading(ours: float, theirs: float, tol: float = 0.5) -> bool:
    """Whether our number is within ``tol`` of a number the source prints (``tol``: half its last digit).

    The blog prints forces in whole newtons ("about 8 N"), so a force is read as +- 0.5 N.
    """
    return bool(abs(float(ours) - float(theirs)) < tol)


def tips_over(theta, lean: float = 0.1) -> bool:
    """Whether a pole tips over: at the end it leans more than ``lean`` (rad) and the lean still grows.

    Parameters
    ----------
    theta : array_like, shape (n,)
        The pole angle along a run (rad, 0 = upright), n >= 2.
    lean : float
        The smallest final lean (rad) that counts as fallen.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.ndim != 1 or theta.size < 2:
        raise ValueError(f"theta must be a run of at least two angles, shape (n,), got shape {theta.shape}")
    return bool(abs(theta[-1]) > lean and abs(theta[-1]) > abs(theta[-2]))


def much_smaller(big: float, small: float, factor: float = 2.0) -> bool:
    """Whether ``small`` is "much smaller" than ``big``: at least ``factor`` times smaller."""
    return bool(big >= factor * small)
