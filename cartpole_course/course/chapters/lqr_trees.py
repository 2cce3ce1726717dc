"""Pictures for the LQR-trees chapter: the tree in the (theta, theta_dot) plane, and basin maps side by side."""

from __future__ import annotations

import numpy as np

from ...lqr_trees import LQRTree

__all__ = ["branch_paths", "funnel_ellipse", "plot_tree", "plot_basin_maps"]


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
