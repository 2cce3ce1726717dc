r"""LQR-trees: a tree of feedback-stabilised trajectories that leads a region of states to the goal.

Tedrake's LQR-trees (Tedrake 2009; Tedrake, Manchester, Tobenkin and Roberts
2010) cover a region of the state space with *funnels*: each node :math:`j`
of the tree is a point :math:`\bar s_j` of a planned trajectory with a
time-varying LQR controller :math:`a = \bar a_j + K_j (s - \bar s_j) + k_j`,
the quadratic part :math:`S_j` of its cost-to-go and a level :math:`\rho_j`.
Its funnel is

.. math::

    \mathcal F_j = \{ s : V_j(s) = (s - \bar s_j)^\top S_j (s - \bar s_j) \le \rho_j \},

(angle difference wrapped). Every node has a successor (the next point of its
trajectory, or at a trajectory's end the node of the tree it connects to);
the goal node (index 0, the upright at the centre with the time-invariant
LQR) is its own successor. Here the funnels are estimated by simulation, as
in Reist and Tedrake (2010): a level only ever shrinks, to exclude a state
from which a simulation was seen to fail (:mod:`cartpole_course.lqr_trees.build`).

The tree's policy executes the tree: a state is assigned once to the entry
node that contains it with the smallest :math:`V_j` (or, outside every
funnel, to the entry node with the smallest :math:`V_j / \rho_j`), and then
follows the successors, one node per time step, to the goal.

This module holds the tree (:class:`LQRTree`), its policy
(:class:`TreePolicy`) and its portable file format (npz, no pickle);
:func:`cartpole_course.lqr_trees.build.build_tree` grows a tree. Both are
re-exported here.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validate import as_state, check_params, positive_real
from ..params import CartPoleParams
from ..system.physics import step_unchecked

__all__ = ["FORMAT_VERSION", "LQRTree", "TreePolicy", "TreeFileError", "quadratic_forms"]

#: Version of the tree file format written by :meth:`LQRTree.save`.
FORMAT_VERSION = 1

_NODE_FIELDS = ("x", "u", "K", "k", "S", "rho", "next", "ttg", "branch", "entry")


class TreeFileError(ValueError):
    """A tree file that :meth:`LQRTree.load` cannot read: another kind of file, a damaged one, another
    format version, or arrays that do not fit each other (the message names the file)."""


def _wrap(a):
    a = np.asarray(a, dtype=np.float64)
    return a - (2.0 * np.pi) * np.floor((a + np.pi) * (0.5 / np.pi))     # into [-pi, pi)


def quadratic_forms(states, x, S):
    r"""All the quadratic forms :math:`V_j(s_i) = (s_i - x_j)^\top S_j (s_i - x_j)`, angle wrapped.

    Parameters
    ----------
    states : ndarray, shape (n, 4)
    x : ndarray, shape (m, 4)
        Node states.
    S : ndarray, shape (m, 4, 4)
        Symmetric node matrices.

    Returns
    -------
    ndarray, shape (n, m)
    """
    # The angle enters wrapped, so only its terms are formed pair by pair; the rest is
    # [x, x_dot, theta_dot] = u, quadratic in the state's u: two matrix products.
    states = np.asarray(states, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    S = np.asarray(S, dtype=np.float64)
    u = [0, 1, 3]
    Suu, Stu = S[:, u][:, :, u], S[:, 2, u]                                # (m, 3, 3), (m, 3)
    su, xu = states[:, u], x[:, u]
    pairs = [(a, b) for a in range(3) for b in range(a, 3)]
    P = np.stack([su[:, a] * su[:, b] for a, b in pairs], axis=1)           # (n, 6)
    W = np.stack([Suu[:, a, b] * (1.0 if a == b else 2.0) for a, b in pairs], axis=1)   # (m, 6)
    Sx = np.einsum("mab,mb->ma", Suu, xu)
    V = P @ W.T - 2.0 * (su @ Sx.T) + np.einsum("ma,ma->m", xu, Sx)[None]   # (u_i - u_j)^T Suu (u_i - u_j)
    c = su @ Stu.T - np.einsum("ma,ma->m", Stu, xu)[None]                  # Stu . (u_i - u_j)
    dth = states[:, 2, None] - x[None, :, 2]
    dth -= (2.0 * np.pi) * np.floor((dth + np.pi) * (0.5 / np.pi))         # wrapped into [-pi, pi)
    V += dth * (2.0 * c + S[None, :, 2, 2] * dth)
    return V


@dataclass
class LQRTree:
    """An LQR-tree: nodes with controllers and funnels, for one robot and one force limit.

    Attributes
    ----------
    params : CartPoleParams
        The robot the tree was built for.
    force_limit : float
        Actuator limit (N); the policy's forces are clipped to it.
    Q : ndarray, shape (4,)
        Diagonal state weights of every LQR of the tree (cost form, per step).
    R : float
        Force weight (per step, per N²).
    x : ndarray, shape (N, 4)
        Nominal state of each node; node 0 is the goal (0).
    u : ndarray, shape (N,)
        Nominal force (N).
    K : ndarray, shape (N, 4)
        Feedback gain, :math:`a = u_j + K_j (s - x_j) + k_j`.
    k : ndarray, shape (N,)
        Constant term of the affine TVLQR (N).
    S : ndarray, shape (N, 4, 4)
        Funnel matrix (quadratic part of the cost-to-go).
    rho : ndarray, shape (N,)
        Funnel level.
    next : ndarray of int, shape (N,)
        Successor node; ``next[0] == 0``.
    ttg : ndarray of int, shape (N,)
        Steps from the node to the goal along the tree.
    branch : ndarray of int, shape (N,)
        Trajectory (branch) of the node; -1 for the goal.
    entry : ndarray of bool, shape (N,)
        Whether a state may be assigned to the node (every ``entry_stride``-th
        node of a branch, and the goal); only entry nodes' funnels count.
    info : dict
        How the tree was built (seed, region, samples, simulations, timings, ...).
    """

    params: CartPoleParams
    force_limit: float
    Q: np.ndarray
    R: float
    x: np.ndarray
    u: np.ndarray
    K: np.ndarray
    k: np.ndarray
    S: np.ndarray
    rho: np.ndarray
    next: np.ndarray
    ttg: np.ndarray
    branch: np.ndarray
    entry: np.ndarray
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        _check_tree(self)

    # ------------------------------------------------------------ structure
    @property
    def n_nodes(self) -> int:
        return int(self.x.shape[0])

    @property
    def n_branches(self) -> int:
        return int(self.branch.max()) + 1 if self.n_nodes > 1 else 0

    @property
    def policy(self) -> "TreePolicy":
        """A fresh batched policy ``states (..., 4) -> forces (...)`` that executes the tree.

        Each access returns a new :class:`TreePolicy` with empty memory, so
        ``simulate(tree.policy, ...)`` and ``basin_of_attraction(tree.policy, ...)``
        each run the tree from scratch.
        """
        return TreePolicy(self)

    def entry_nodes(self) -> np.ndarray:
        """Indices of the entry nodes (int array)."""
        return np.flatnonzero(self.entry)

    def select(self, states, chunk: int = 2_000_000):
        """Assign states to entry nodes: the containing funnel with the smallest V, else the smallest V/rho.

        Parameters
        ----------
        states : array_like, shape (..., 4)
        chunk : int
            Pairs (state, node) evaluated at once (memory).

        Returns
        -------
        node : ndarray of int, shape (...)
        inside : ndarray of bool, shape (...)
            Whether the state lies in the chosen node's funnel.
        value : ndarray, shape (...)
            :math:`V_j(s)` of the chosen node.
        """
        s = as_state(states)
        flat = s.reshape(-1, 4)
        idx = self.entry_nodes()
        X, S, rho = self.x[idx], self.S[idx], self.rho[idx]
        node = np.empty(len(flat), dtype=np.int64)
        inside = np.empty(len(flat), dtype=bool)
        value = np.empty(len(flat))
        rows = max(1, chunk // max(1, len(idx)))
        for a in range(0, len(flat), rows):
            V = quadratic_forms(flat[a:a + rows], X, S)
            ins = V <= rho
            has = ins.any(axis=1)
            j_in = np.argmin(np.where(ins, V, np.inf), axis=1)
            j_out = np.argmin(V / rho, axis=1)
            j = np.where(has, j_in, j_out)
            node[a:a + rows] = idx[j]
            inside[a:a + rows] = has
            value[a:a + rows] = V[np.arange(len(j)), j]
        shape = s.shape[:-1]
        return node.reshape(shape), inside.reshape(shape), value.reshape(shape)

    def in_goal_funnel(self, states) -> np.ndarray:
        """Whether each state lies in the goal's funnel, :math:`V_0(s) \\le \\rho_0`, shape (...)."""
        s = as_state(states)
        flat = s.reshape(-1, 4)
        V = quadratic_forms(flat, self.x[:1], self.S[:1])[:, 0]
        return (V <= self.rho[0]).reshape(s.shape[:-1])

    def contains(self, states) -> np.ndarray:
        """Whether each state lies in some entry node's funnel, shape (...)."""
        return self.select(states)[1]

    def force(self, states, node) -> np.ndarray:
        """The force of ``node``'s controller at ``states`` (clipped to the force limit), shape (...)."""
        s = np.asarray(states, dtype=np.float64)
        j = np.asarray(node)
        d = s - self.x[j]
        d[..., 2] = _wrap(d[..., 2])
        K = self.K[j]
        a = self.u[j] + self.k[j] + d[..., 0] * K[..., 0] + d[..., 1] * K[..., 1] \
            + d[..., 2] * K[..., 2] + d[..., 3] * K[..., 3]
        return np.clip(a, -self.force_limit, self.force_limit)

    # ------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write the tree to ``path`` (npz: arrays plus a JSON header; no pickle).

        The header records the format version, the robot's parameters, the
        force limit, the weights and ``info``.
        """
        path = Path(path)
        header = {"format": "cartpole_course.LQRTree", "version": FORMAT_VERSION,
                  "params": {f: getattr(self.params, f) for f in self.params.__dataclass_fields__},
                  "force_limit": float(self.force_limit), "Q": [float(q) for q in self.Q], "R": float(self.R),
                  "info": _plain(self.info)}
        arrays = {name: getattr(self, name) for name in _NODE_FIELDS}
        with open(path, "wb") as fh:
            np.savez_compressed(fh, header=np.array(json.dumps(header)), **arrays)
        return path

    @classmethod
    def load(cls, path) -> "LQRTree":
        """Read a tree written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If there is no file at ``path``.
        TreeFileError
            A ``ValueError``: if the file is not a tree file (another kind of file, a
            damaged or truncated one), has another format version, or holds arrays that
            do not fit each other; the message names the file, what was expected and
            what was found.
        """
        import zipfile
        import zlib

        from .._validate import check_file_kind

        path = Path(path)
        expected = "an LQR-tree file written by LQRTree.save (a numpy .npz archive)"
        check_file_kind(path, expected, ("a numpy .npz archive",), what="LQRTree.load: tree file",
                        error=TreeFileError)
        try:
            with np.load(path, allow_pickle=False) as data:
                files = set(data.files)
                arrays = {name: data[name] for name in files}
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as exc:
            raise TreeFileError(f"LQRTree.load: tree file {path}: expected {expected}, but found a damaged "
                                f"archive ({type(exc).__name__}: {exc})") from None
        missing = sorted({"header", *_NODE_FIELDS} - files)
        if missing:
            raise TreeFileError(f"{path} is not an LQR-tree file written by LQRTree.save: expected the arrays "
                                f"header, {', '.join(_NODE_FIELDS)}, but found a numpy .npz archive of "
                                f"{sorted(files)} (missing: {missing})")
        try:
            header = json.loads(str(arrays.pop("header")))
        except ValueError as exc:
            raise TreeFileError(f"{path} is not an LQR-tree file: its header is not JSON ({exc})") from None
        if not isinstance(header, dict) or header.get("format") != "cartpole_course.LQRTree":
            found = header.get("format") if isinstance(header, dict) else header
            raise TreeFileError(f"{path} is not an LQR-tree file (format {found!r})")
        if header.get("version") != FORMAT_VERSION:
            raise TreeFileError(f"{path} has tree file format version {header.get('version')!r}; this package "
                                f"reads version {FORMAT_VERSION}. Rebuild the tree with build_tree.")
        arrays = {name: arrays[name] for name in _NODE_FIELDS}
        try:
            return cls(params=CartPoleParams(**header["params"]), force_limit=header["force_limit"],
                       Q=np.array(header["Q"]), R=header["R"], info=header["info"], **arrays)
        except (KeyError, TypeError, ValueError) as exc:
            what = f"the header lacks {exc}" if isinstance(exc, KeyError) else str(exc)
            raise TreeFileError(f"tree file {path}: its contents do not fit each other: {what}") from None


def _check_tree(tree: "LQRTree") -> None:
    """Refuse a tree whose fields do not fit each other (shapes, index ranges), naming the field."""
    check_params(tree.params, "LQRTree.params")
    positive_real(tree.force_limit, "LQRTree.force_limit", note="N")
    if np.shape(tree.Q) != (4,) or not np.all(np.isfinite(np.asarray(tree.Q, dtype=np.float64))):
        raise ValueError(f"LQRTree.Q must be 4 finite diagonal weights, shape (4,), got shape {np.shape(tree.Q)}")
    positive_real(tree.R, "LQRTree.R")
    for name in _NODE_FIELDS:
        value = getattr(tree, name)
        if not isinstance(value, np.ndarray):
            try:
                setattr(tree, name, np.asarray(value))
            except (TypeError, ValueError) as exc:
                raise TypeError(f"LQRTree.{name} must be an array, got {type(value).__name__}") from exc
    x = tree.x
    if x.ndim != 2 or x.shape[1] != 4 or x.shape[0] < 1:
        raise ValueError(f"LQRTree.x must have shape (N, 4) with N >= 1 nodes, got shape {x.shape}")
    n = x.shape[0]
    shapes = {"u": (n,), "K": (n, 4), "k": (n,), "S": (n, 4, 4), "rho": (n,), "next": (n,), "ttg": (n,),
              "branch": (n,), "entry": (n,)}
    for name, want in shapes.items():
        got = getattr(tree, name).shape
        if got != want:
            raise ValueError(f"LQRTree.{name} must have shape {want} to match x's {n} nodes, got shape {got}")
    for name in ("x", "u", "K", "k", "S"):
        a = getattr(tree, name)
        if a.dtype.kind not in "fiu":
            raise TypeError(f"LQRTree.{name} must be an array of numbers, got dtype {a.dtype}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"LQRTree.{name} must be finite, got NaN or inf at {int(np.sum(~np.isfinite(a)))} "
                             f"of its {a.size} values")
    rho = tree.rho
    if rho.dtype.kind not in "fiu":
        raise TypeError(f"LQRTree.rho must be an array of numbers, got dtype {rho.dtype}")
    bad = np.flatnonzero(np.isnan(rho) | (rho < 0))
    if bad.size:
        raise ValueError(f"LQRTree.rho (funnel levels) must be >= 0 and not NaN; node {bad[0]} has "
                         f"rho = {float(rho[bad[0]])!r}")
    for name in ("next", "ttg", "branch"):
        if getattr(tree, name).dtype.kind not in "iu":
            raise TypeError(f"LQRTree.{name} must be an integer array, got dtype {getattr(tree, name).dtype}")
    if tree.entry.dtype.kind != "b":
        raise TypeError(f"LQRTree.entry must be a bool array, got dtype {tree.entry.dtype}")
    bad = np.flatnonzero((tree.next < 0) | (tree.next >= n))
    if bad.size:
        raise ValueError(f"LQRTree.next must hold node indices in [0, {n}); node {bad[0]} has next = "
                         f"{tree.next[bad[0]]}")
    if tree.next[0] != 0 or not tree.entry[0]:
        raise ValueError(f"LQRTree: node 0 must be the goal, its own successor and an entry node; got "
                         f"next[0] = {tree.next[0]}, entry[0] = {bool(tree.entry[0])}")


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class TreePolicy:
    r"""Executes an :class:`LQRTree` on a batch of states; get one from :attr:`LQRTree.policy`.

    On the first call each state is assigned to a node: the goal if the state
    lies in the goal's funnel (whose level was found by simulating the goal's
    LQR alone), otherwise :meth:`LQRTree.select`'s choice. (Without the first
    rule a state near upright can be handed to a swing-up branch whose funnel
    happens to give it a smaller :math:`V`, and that branch may swing the pole
    far from upright on its way to the goal.) On later calls with a batch of the same shape, a state that is where the
    previous force took it (one :func:`cartpole_course.step_unchecked` of the
    tree's robot, within ``tol`` in every component; a slightly different robot
    passes this test) moves on to the successor of its node; any other state is
    assigned afresh. States off the track (|x| > ``params.x_threshold``) get 0.

    Parameters
    ----------
    tree : LQRTree
    tol : float
        Tolerance of the continuity test (m, m/s, rad, rad/s).
    """

    def __init__(self, tree: LQRTree, tol: float = 0.1):
        if not isinstance(tree, LQRTree):
            raise TypeError(f"TreePolicy: tree must be an LQRTree, got {type(tree).__name__}")
        self.tree, self.tol = tree, positive_real(tol, "TreePolicy: tol")
        self.reset()

    def reset(self):
        """Forget the assignment of every state."""
        self.node = None
        self._prev = None
        self._force = None
        self.n_assigned = 0

    def __call__(self, states):
        s = np.asarray(states, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != 4:
            raise ValueError(f"state must have shape (..., 4), got shape {s.shape}")
        tree = self.tree
        flat = s.reshape(-1, 4)
        n = flat.shape[0]
        on = np.abs(flat[:, 0]) <= tree.params.x_threshold
        if self.node is None or self.node.shape[0] != n:
            node = np.zeros(n, dtype=np.int64)
            fresh = on
        else:
            pred = step_unchecked(self._prev, self._force, tree.params)
            err = np.abs(flat - pred)
            err[:, 2] = np.abs(_wrap(flat[:, 2] - pred[:, 2]))
            node = tree.next[self.node]
            fresh = on & ~np.all(err <= self.tol, axis=1)
        if fresh.any():
            chosen = tree.select(flat[fresh])[0]
            node[fresh] = np.where(tree.in_goal_funnel(flat[fresh]), 0, chosen)
            self.n_assigned += int(fresh.sum())
        force = np.where(on, tree.force(flat, node), 0.0)
        self.node, self._prev, self._force = node, flat.copy(), force
        return force.reshape(s.shape[:-1])
