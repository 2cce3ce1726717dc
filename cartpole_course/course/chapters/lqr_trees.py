"""The LQR-trees chapter: pictures of the tree and of basin maps, and report 003's claims beside our numbers.

* :func:`plot_tree`, :func:`plot_basin_maps`: the tree in the (theta, theta_dot) plane, and maps side by side;
* :func:`failure_rate_bound`: an exact upper confidence bound on a failure rate from independent tests;
* :func:`iteration_stats`, :func:`same_outcome`, :func:`within_relative`, :func:`report003_claims`: the case
  study of report 003's variant of LQR-trees,
  under either reading of the unit of its grid's theta_dot (``"rad"``, as its text says, or ``"deg"``);
* :func:`report003_b_formula`: the vector report 003 prints as its ``B_i``, evaluated for a robot.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

from ...lqr_trees import LQRTree
from ...params import CartPoleParams
from .claims import Claim

__all__ = ["REPORT003_VARIANT", "READINGS", "branch_paths", "failure_rate_bound", "funnel_ellipse", "iteration_stats",
           "plot_basin_maps", "plot_tree", "report003_b_formula", "report003_claims", "same_outcome", "within_relative"]

#: Report 003's results for its variant ("Results"): mean iterations to eps = 0.01 for the variant, for the
#: variant with the origin as its only control point, and for its earlier plain LQR.
REPORT003_VARIANT = {"variant": 89.72, "origin_only": 91.3, "earlier_lqr": 107.0}

#: The two readings of the unit of the grid's theta_dot in [-100, 100]: the report's text says "radians/sec".
READINGS = {"rad": "θ̇ in rad/s (the report's text)", "deg": "θ̇ in deg/s"}


def _wrap(a):
    return np.remainder(np.asarray(a) + np.pi, 2 * np.pi) - np.pi


def branch_paths(tree: LQRTree):
    """The nominal (theta, theta_dot) path of every branch, wrapped, split where the angle wraps.

    Returns
    -------
    list of (ndarray (k,), ndarray (k,)), one or more pieces per branch.
    """
    pieces = []
    for b in range(tree.n_branches):
        idx = np.flatnonzero(tree.branch == b)
        th, om = _wrap(tree.x[idx, 2]), tree.x[idx, 3]
        cuts = np.flatnonzero(np.abs(np.diff(th)) > np.pi) + 1
        pieces.extend(zip(np.split(th, cuts), np.split(om, cuts)))
    return pieces


def funnel_ellipse(tree: LQRTree, node: int, n: int = 60):
    r"""The funnel of ``node`` cut by the plane through its own nominal x and x_dot: (theta, theta_dot) points.

    The cut :math:`\{(\theta, \dot\theta): [0, 0, d_\theta, d_{\dot\theta}] S_j [\dots]^\top \le \rho_j\}` is an
    ellipse around the node, shape (n, 2).
    """
    S2 = tree.S[node][2:, 2:]
    w, v = np.linalg.eigh(S2)
    t = np.linspace(0, 2 * np.pi, n)
    pts = (v @ (np.sqrt(tree.rho[node] / w)[:, None] * np.vstack([np.cos(t), np.sin(t)]))).T
    return pts + tree.x[node, 2:]


def plot_tree(tree: LQRTree, ax, n_grid: int = 121, every: int = 6, coverage=True):
    """Draw the tree in the (theta, theta_dot) plane.

    Light blue: grid states at x = x_dot = 0 that lie in some funnel. Grey lines: the branches'
    nominal paths (a branch starts where its planner started and ends where it entered the tree).
    Orange: funnels of every ``every``-th entry node, cut through the node. Black: the goal's funnel.
    """
    th, om = np.linspace(-np.pi, np.pi, n_grid), np.linspace(-8.0, 8.0, n_grid)
    if coverage:
        T, O = np.meshgrid(th, om, indexing="ij")
        inside = tree.contains(np.stack([0 * T, 0 * T, T, O], axis=-1))
        ax.contourf(th, om, inside.T.astype(float), levels=[-0.5, 0.5, 1.5], colors=["white", "#cfe3f3"])
    for p_th, p_om in branch_paths(tree):
        ax.plot(p_th, p_om, color="0.45", linewidth=0.4)
    entries = np.flatnonzero(tree.entry)[1:]
    for j in entries[::every]:
        e = funnel_ellipse(tree, j)
        ax.plot(_wrap(e[:, 0]), e[:, 1], ".", color="tab:orange", markersize=0.6)
    g = funnel_ellipse(tree, 0)
    ax.plot(g[:, 0], g[:, 1], color="k", linewidth=1.2)
    starts = [np.flatnonzero(tree.branch == b)[0] for b in range(tree.n_branches)]
    ax.plot(_wrap(tree.x[starts, 2]), tree.x[starts, 3], ".", color="tab:blue", markersize=2.5)
    ax.set_xlim(-np.pi, np.pi)
    ax.set_ylim(-8.0, 8.0)
    ax.set_xlabel(r"$\theta$ (rad)")
    ax.set_ylabel(r"$\dot\theta$ (rad/s)")
    return ax


def plot_basin_maps(maps, theta, theta_dot, axes, colors=None):
    """One basin map per axis: ``maps`` is {title: success (m, k)} on the grid ``theta`` x ``theta_dot``."""
    colors = colors or ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:red", "tab:brown"]
    for ax, (title, ok), c in zip(np.ravel(axes), maps.items(), colors * 3):
        ax.contourf(theta, theta_dot, np.asarray(ok).T.astype(float), levels=[-0.5, 0.5, 1.5], colors=["white", c])
        ax.set_title(f"{title}: {100 * np.mean(ok):.1f} %", fontsize=9)
        ax.set_xlabel(r"$\theta$ (rad)")
        ax.plot(0, 0, "k+")
    np.ravel(axes)[0].set_ylabel(r"$\dot\theta$ (rad/s)")
    return axes


def failure_rate_bound(failures: int, n: int, confidence: float = 0.95) -> float:
    r"""One-sided exact (Clopper-Pearson) upper confidence bound on a failure rate.

    The largest rate :math:`p` at which ``failures`` or fewer failures in ``n`` independent tests still have
    probability :math:`1 - c`: the :math:`c`-quantile of :math:`\mathrm{Beta}(k + 1, n - k)`. With no failure it
    is :math:`1 - (1 - c)^{1/n} \approx 3/n` for :math:`c = 0.95` (the "rule of three"). The tests must be a sample
    fixed in advance, not the last of a series repeated until it came out clean.

    Parameters
    ----------
    failures : int
        Failures observed, ``0 <= failures <= n``.
    n : int
        Independent tests, ``n >= 1``.
    confidence : float
        The confidence level :math:`c`, in (0, 1).

    Returns
    -------
    float, the bound in [0, 1].
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if int(failures) != failures or not 0 <= failures <= n:
        raise ValueError(f"failures must be an integer in [0, n] = [0, {n}], got {failures!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if failures == n:
        return 1.0
    return float(stats.beta.ppf(confidence, failures + 1, n - failures))


def report003_b_formula(params: CartPoleParams) -> np.ndarray:
    r"""The vector report 003 prints as its :math:`B_i`, with a robot's numbers put in.

    The report ("Formulation of Our Model") writes, with :math:`M` the cart's mass, :math:`m` the pole's and
    :math:`l` the whole rod's length (:math:`2\ell`),

    .. math:: B_i = \Bigl[0,\ \frac{1}{M + m},\ 0,\ \frac{-2}{l \cdot 1.1 \cdot (\frac43 + 1.1)}\Bigr].

    The two literal 1.1 are kept as printed (for Gymnasium's robot :math:`M + m = 1.1`).

    Returns
    -------
    ndarray, shape (4, 1)
    """
    rod = 2.0 * params.length
    return np.array([[0.0], [1.0 / (params.mass_cart + params.mass_pole)], [0.0],
                     [-2.0 / (rod * 1.1 * (4.0 / 3.0 + 1.1))]])


def iteration_stats(steps):
    """Fraction of a grid that gets within eps, and the mean and median iterations of those states.

    Parameters
    ----------
    steps : ndarray of int, shape (m, k)
        Steps to get within eps from each grid state, -1 where it never does.

    Returns
    -------
    (fraction, mean, median) : tuple of float; mean and median are nan when no state gets there.
    """
    steps = np.asarray(steps)
    ok = steps >= 0
    if not ok.any():
        return 0.0, float("nan"), float("nan")
    return float(ok.mean()), float(steps[ok].mean()), float(np.median(steps[ok]))


def same_outcome(a, b) -> float:
    """Fraction of the grid where two step maps (-1: never) agree on whether the state gets within eps."""
    return float(((np.asarray(a) >= 0) == (np.asarray(b) >= 0)).mean())


def within_relative(ours: float, theirs: float, tol: float = 0.05) -> bool:
    """Whether ``ours`` is within ``tol`` of ``theirs``, relative to ``theirs`` (0.05: within 5 %).

    False when ``ours`` is nan (no state of the grid got within eps, so there is no mean to compare).
    """
    return bool(abs(ours - theirs) <= tol * abs(theirs))


def report003_claims(variant, reading: str, tol: float = 0.05) -> list:
    """Report 003's claims about its variant of LQR-trees beside the stored maps, under one reading of the grid.

    Parameters
    ----------
    variant : mapping
        The study's ``variant`` arrays: ``{reading}_lqr_angle`` (origin only) and ``{reading}_near_angle``
        (the variant), steps to eps in the (theta, theta_dot) norm, each shape (m, k), -1 = never.
    reading : {"rad", "deg"}
        The unit in which the grid's theta_dot in [-100, 100] is read.
    tol : float
        Relative tolerance for a mean number of iterations to agree (0.05: within 5 %).

    Returns
    -------
    list of Claim
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {sorted(READINGS)}, got {reading!r}")
    lqr_steps, tree_steps = variant[f"{reading}_lqr_angle"], variant[f"{reading}_near_angle"]
    lqr_mean, tree_mean = iteration_stats(lqr_steps)[1], iteration_stats(tree_steps)[1]
    same = same_outcome(lqr_steps, tree_steps)
    theirs = REPORT003_VARIANT
    unit = READINGS[reading].split(" (")[0]
    pct = f"within {100 * tol:g} %"
    return [
        Claim("003", "variant: mean iterations to eps = 0.01", f"{theirs['variant']:.2f}", f"{tree_mean:.2f}",
              within_relative(tree_mean, theirs["variant"], tol), f"{unit}, (theta, theta_dot) norm; {pct}"),
        Claim("003", "origin as the only point: mean iterations", f"{theirs['origin_only']:.1f}", f"{lqr_mean:.2f}",
              within_relative(lqr_mean, theirs["origin_only"], tol), f"{unit}; {pct}"),
        Claim("003", "plain LQR (earlier code): mean iterations", f"{theirs['earlier_lqr']:.1f}", f"{lqr_mean:.2f}",
              None, "their earlier linearisation is not given; ours is the origin-only controller"),
        Claim("003", "the variant is only marginally faster",
              f"{theirs['variant']:.2f} vs {theirs['origin_only']:.1f}", f"{tree_mean:.2f} vs {lqr_mean:.2f}",
              within_relative(tree_mean, lqr_mean, tol), f"{unit}; difference {pct}"),
        Claim("003", "basin the same for LQR and the variant", "identical", f"{100 * same:.2f} % of states agree",
              same >= 0.99, f"{unit}; agree if >= 99 % of the grid has the same outcome"),
    ]
