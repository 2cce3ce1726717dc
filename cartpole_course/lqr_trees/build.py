r"""Growing an LQR-tree by simulation (Reist and Tedrake 2010), batched.

The algorithm, with every simulation of a round run as one batch:

1. **Goal.** The time-invariant LQR at the upright (:func:`~cartpole_course.lqr_trees_tvlqr.goal_lqr`)
   and its funnel level :math:`\rho_0` (:func:`goal_funnel`): the largest level
   set of :math:`s^\top S s` from which every sampled state, under the clamped
   LQR, stays in the level set, stays on the track and settles within the
   basin tolerances.
2. **Rounds.** Draw a batch of states from the region. Each state is either in
   a funnel (it is assigned to a node, :meth:`LQRTree.select`) or not; a state
   outside every funnel is handed to the *planner*, the swing-up chapter's
   energy shaping with a force limit a little below the actuator's, which runs
   until the state enters some funnel ("plans to the tree"). From there the
   tree is executed. A rollout *succeeds* when it reaches the goal node inside
   the goal funnel within the horizon, and fails if the cart leaves the track
   or time runs out.
3. **Falsify.** A failed rollout was in node :math:`j_t` at state :math:`s_t`
   for every step :math:`t` it spent in the tree; each such state would fail
   again, so :math:`\rho_{j_t} \leftarrow \min(\rho_{j_t}, (1 - \epsilon)
   V_{j_t}(s_t))` at every entry node on the path. Levels only shrink.
4. **Grow.** A state that started outside every funnel and succeeded gives a
   new branch: the planner's trajectory up to where it entered the tree,
   stabilised by a time-varying LQR that ends in the entered node's cost-to-go
   (:func:`~cartpole_course.lqr_trees_tvlqr.tvlqr`). New nodes start with the
   level ``rho_init`` and are falsified like the others.
5. **Stop** after ``n_consecutive`` consecutive samples that were in a funnel
   and succeeded (or when a budget runs out).
"""

from __future__ import annotations

import math
import numbers
import time

import numpy as np

from .._validate import as_state, check_params, integer, positive_real
from ..control.basins import DEFAULT_TOL
from ..control.energy import energy_shaping_policy
from .tree import LQRTree, quadratic_forms
from .plan import EnergyPlanner
from .tvlqr import goal_lqr, tvlqr
from ..params import CartPoleParams
from ..system.physics import step_unchecked
from ..system.simulate import linear_policy, simulate, wrap_angle

__all__ = ["build_tree", "goal_funnel", "run_tree", "falsify", "shrunk_levels", "add_branch", "sample_in_ellipsoid", "check_region",
           "TreeRun"]


# --------------------------------------------------------------- checks
def check_region(region) -> np.ndarray:
    """``region`` as a (2, 4) array ``[low, high]`` with low < high in every component, or a ValueError."""
    try:
        r = np.asarray(region, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"region must be (low, high), two 4-vectors, got {type(region).__name__}") from exc
    if r.shape != (2, 4):
        raise ValueError(f"region must be (low, high), two 4-vectors [x, x_dot, theta, theta_dot]; got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("region must be finite")
    bad = np.flatnonzero(r[0] >= r[1])
    if bad.size:
        names = ["x", "x_dot", "theta", "theta_dot"]
        raise ValueError(f"region low must be < high in every component; low >= high for "
                         f"{[names[i] for i in bad]}: low {r[0].tolist()}, high {r[1].tolist()}")
    return r


def _check_force_limit(force_limit) -> float:
    """The force limit (N): a TypeError for a non-number, a ValueError unless finite and > 0."""
    return positive_real(force_limit, "force_limit", type_error=TypeError, note="N")


def _number_in(value, name, low, high, low_open=True, high_open=False) -> float:
    """A real number in the interval from ``low`` to ``high`` (open or closed at each end), or a clear error."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    above = value > low if low_open else value >= low
    below = value < high if high_open else value <= high
    if not (above and below):   # NaN fails both
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return float(value)


def sample_in_ellipsoid(S, rho, n, rng) -> np.ndarray:
    r"""``n`` deviations drawn uniformly from :math:`\{z : z^\top S z \le \rho\}`, shape (n, 4)."""
    z = rng.standard_normal((n, 4))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    z *= rng.uniform(size=(n, 1)) ** 0.25
    L = np.linalg.cholesky(np.linalg.inv(S))
    return (z @ L.T) * math.sqrt(rho)


# ----------------------------------------------------------- the goal
def goal_funnel(params, K, S, force_limit, rng, *, n_samples=800, steps=500, hold_steps=50, tol=DEFAULT_TOL,
                rho0=1e4, rounds=20, margin=0.99):
    r"""The goal funnel's level by falsification: the largest tested :math:`\rho` that holds.

    Sample ``n_samples`` states uniformly in :math:`\{s^\top S s \le \rho\}`,
    run the clamped LQR :math:`a = \mathrm{clip}(K s)` for ``steps`` steps
    and call a sample failed if it leaves the level set, leaves the track, or
    is not within ``tol`` for the last ``hold_steps`` steps. If any failed,
    shrink :math:`\rho` below the smallest :math:`s^\top S s` on a failed
    path before it left the level set or the track (for a start that only
    failed to settle in time, below its own value) and repeat with a fresh sample.

    Returns
    -------
    rho : float
    n_simulations : int
    """
    tol = np.asarray(tol, dtype=np.float64)
    policy = linear_policy(K)
    rho, sims = float(rho0), 0
    for _ in range(rounds):
        s0 = sample_in_ellipsoid(S, rho, n_samples, rng)
        roll = simulate(policy, s0, steps, params, force_limit=force_limit)
        sims += n_samples
        st = roll.states.copy()
        st[..., 2] = wrap_angle(st[..., 2])
        V = np.einsum("tni,ij,tnj->tn", st, S, st)
        out = V > rho
        settled = np.all(np.abs(st[-(hold_steps + 1):]) <= tol, axis=(0, -1))
        fail = roll.left_track | out.any(axis=0) | ~settled
        if not fail.any():
            return rho, sims
        # every state before leaving the level set (or the track) leads out too; a start that merely has
        # not settled in time proves only itself wrong (a later state would get a fresh time budget)
        event = out | (np.abs(roll.states[..., 0]) > params.x_threshold)
        first = np.where(event.any(axis=0), event.argmax(axis=0), 1)
        before = np.where(np.arange(steps + 1)[:, None] < first[None], V, np.inf)
        rho = margin * float(before[:, fail].min())
    return rho, sims


# ----------------------------------------------------- batched tree rollouts
class TreeRun:
    """What :func:`run_tree` saw for each rollout of the batch (arrays of shape (n,) unless stated)."""

    def __init__(self, n, horizon):
        self.success = np.zeros(n, dtype=bool)
        self.in_funnel = np.zeros(n, dtype=bool)       # in a funnel at the start
        self.entry_step = np.full(n, -1)               # step at which the tree took over (0: at once)
        self.entry_node = np.full(n, -1)
        self.end_step = np.full(n, horizon)
        self.left = np.zeros(n, dtype=bool)            # failed by leaving the track
        self.plan_states = np.full((horizon + 1, n, 4), np.nan)   # the planner's states, before entry
        self.plan_forces = np.full((horizon, n), np.nan)
        self.visit_node = np.full((horizon + 1, n), -1)  # entry node occupied at each step (tree mode)
        self.visit_value = np.full((horizon + 1, n), np.inf)


def run_tree(tree: LQRTree, states0, horizon: int, *, planner=None, check_every: int = 5,
             deep: float = 1.0) -> TreeRun:
    r"""Run the tree from a batch of states, with ``planner`` outside the funnels, until success or failure.

    Parameters
    ----------
    tree : LQRTree
    states0 : ndarray, shape (n, 4)
    horizon : int
        Steps allowed to reach the goal funnel.
    planner : callable, optional
        Batched policy used for states outside every funnel until they enter one
        (checked every ``check_every`` steps; a state enters when it is in the
        chosen node's funnel with :math:`V_j \le` ``deep`` :math:`\rho_j`, ``deep`` in (0, 1]). Without
        one, such states are assigned to their nearest node at once. (The rollouts of the build use
        :meth:`~cartpole_course.lqr_trees.LQRTree.select` as it is;
        :class:`~cartpole_course.lqr_trees.TreePolicy` also hands every state in
        the goal's funnel to the goal, whose funnel the build tests on its own.)

    Returns
    -------
    TreeRun
    """
    if not isinstance(tree, LQRTree):
        raise TypeError(f"tree must be an LQRTree, got {type(tree).__name__}")
    s = np.array(as_state(states0, name="states0"))
    if s.ndim != 2:
        raise ValueError(f"states0 must have shape (n, 4), got shape {s.shape}")
    horizon = integer(horizon, "horizon", 0)
    check_every = integer(check_every, "check_every", 1)
    _number_in(deep, "deep", 0.0, 1.0)
    if planner is not None and not callable(planner):
        raise TypeError(f"planner must be None or a batched policy states (n, 4) -> forces (n,), "
                        f"got {type(planner).__name__}")
    n = s.shape[0]
    out = TreeRun(n, horizon)
    node, inside, _ = tree.select(s)
    out.in_funnel[:] = inside
    mode_tree = inside.copy() if planner is not None else np.ones(n, dtype=bool)
    node = np.where(mode_tree, node, -1)
    out.entry_step[mode_tree], out.entry_node[mode_tree] = 0, node[mode_tree]
    active = np.ones(n, dtype=bool)
    S0, rho0, xt = tree.S[0], tree.rho[0], tree.params.x_threshold
    for t in range(horizon + 1):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        st = s[rows]
        tm = mode_tree[rows]
        plan_rows = rows[~tm]
        if plan_rows.size:
            out.plan_states[t, plan_rows] = s[plan_rows]
            if t % check_every == 0 and t > 0:
                j, ins, val = tree.select(s[plan_rows])
                ins &= val <= deep * tree.rho[j]
                enter = plan_rows[ins]
                mode_tree[enter], node[enter] = True, j[ins]
                out.entry_step[enter], out.entry_node[enter] = t, j[ins]
                tm = mode_tree[rows]
        tree_rows = rows[tm]
        if tree_rows.size:
            j = node[tree_rows]
            d = s[tree_rows] - tree.x[j]
            d[:, 2] = wrap_angle(d[:, 2])
            V = np.einsum("ni,nij,nj->n", d, tree.S[j], d)
            ent = tree.entry[j]
            out.visit_node[t, tree_rows[ent]], out.visit_value[t, tree_rows[ent]] = j[ent], V[ent]
            done = (j == 0) & (V <= rho0)
            out.success[tree_rows[done]] = True
            out.end_step[tree_rows[done]] = t
            active[tree_rows[done]] = False
        if t == horizon:
            break
        rows = np.flatnonzero(active)
        f = np.zeros(rows.size)
        tm = mode_tree[rows]
        if tm.any():
            f[tm] = tree.force(s[rows[tm]], node[rows[tm]])
            node[rows[tm]] = tree.next[node[rows[tm]]]
        if (~tm).any():
            f[~tm] = planner(s[rows[~tm]])
            out.plan_forces[t, rows[~tm]] = f[~tm]
        s[rows] = step_unchecked(s[rows], f, tree.params)
        off = rows[np.abs(s[rows, 0]) > xt]
        active[off] = False
        out.end_step[off] = t + 1
        out.left[off] = True
    return out


def shrunk_levels(rho, run: TreeRun, margin: float = 0.99) -> np.ndarray:
    """The funnel levels after the failed rollouts of ``run`` (a new array; ``rho`` is not changed).

    A rollout that left the track lowers the level of every entry node it
    occupied to ``margin`` times its :math:`V_j` there (each of those states
    leads off the track); one that ran out of time lowers only the node it
    entered the tree at (a state further along would have had more time).
    Successful rollouts change nothing.
    """
    new = np.array(rho, dtype=np.float64)
    fail = ~run.success
    t = np.arange(run.visit_node.shape[0])[:, None]
    counts = fail & (run.left | (t == run.entry_step[None]))
    nodes, values = run.visit_node[counts], run.visit_value[counts]
    keep = nodes >= 0
    np.minimum.at(new, nodes[keep], margin * values[keep])
    return new


def falsify(tree: LQRTree, run: TreeRun, margin: float = 0.99) -> int:
    """Shrink ``tree``'s funnels along the failed rollouts of ``run`` (:func:`shrunk_levels`).

    Returns how many levels changed.
    """
    new = shrunk_levels(tree.rho, run, margin)
    changed = int(np.sum(new < tree.rho))
    tree.rho = new
    return changed


def add_branch(tree: LQRTree, states, forces, parent: int, rho_init: float, entry_stride: int) -> LQRTree:
    """Append a trajectory that ends where it enters ``parent``'s funnel, with its TVLQR, as a new branch."""
    states = as_state(states, name="states")
    forces = np.asarray(forces, dtype=np.float64)
    if states.ndim != 2 or forces.shape != (states.shape[0] - 1,) or forces.size == 0:
        raise ValueError(f"states must have shape (T + 1, 4) and forces (T,) with T >= 1, got {states.shape} "
                         f"and {forces.shape}")
    off = np.flatnonzero(np.abs(states[:, 0]) > tree.params.x_threshold)
    if off.size:
        raise ValueError(f"the trajectory leaves the track (|x| > {tree.params.x_threshold} m) at step {off[0]}, "
                         f"x = {states[off[0], 0]:.3f} m; a branch must stay on the track")
    if not 0 <= parent < tree.n_nodes:
        raise ValueError(f"parent must be a node index in [0, {tree.n_nodes}), got {parent}")
    e = states[-1] - tree.x[parent]
    e[2] = wrap_angle(e[2])
    ctl = tvlqr(tree.params, states, forces, tree.Q, tree.R, tree.S[parent], offset=e)
    T = forces.shape[0]
    first = tree.n_nodes
    b = tree.n_branches
    new = {
        "x": states[:T], "u": forces, "K": ctl.K, "k": ctl.k, "S": ctl.S[:T],
        "rho": np.full(T, float(rho_init)),
        "next": np.append(np.arange(first + 1, first + T), parent),
        "ttg": tree.ttg[parent] + T - np.arange(T),
        "branch": np.full(T, b), "entry": np.arange(T) % entry_stride == 0,
    }
    for name, values in new.items():
        setattr(tree, name, np.concatenate([getattr(tree, name), values.astype(getattr(tree, name).dtype)]))
    return tree


class _Mirrors:
    """Adds branches, and with ``on`` their mirror images, keeping the node -> mirror node map."""

    def __init__(self, on: bool):
        self.on, self.map = bool(on), np.zeros(1, dtype=np.int64)

    def add(self, tree, states, forces, parent, rho_init, entry_stride):
        a = tree.n_nodes
        add_branch(tree, states, forces, parent, rho_init, entry_stride)
        T = tree.n_nodes - a
        if not self.on:
            self.map = np.append(self.map, np.arange(a, a + T))
            return
        add_branch(tree, -np.asarray(states), -np.asarray(forces), int(self.map[parent]), rho_init, entry_stride)
        self.map = np.concatenate([self.map, np.arange(a + T, a + 2 * T), np.arange(a, a + T)])


def _add_backbone(tree, pairs, planner, starts, horizon, iterations, plan_limit, deep, rho_init, entry_stride):
    """Plan from ``starts`` to the goal funnel with iLQR (warm start: the planner) and add the plans."""
    from .plan import PlanCost, ilqr

    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 4)
    if starts.shape[0] == 0:
        return 0
    params = tree.params
    warm = simulate(planner, starts, horizon, params)
    w0 = np.arctanh(np.clip(warm.forces.T / plan_limit, -0.995, 0.995))
    plan = ilqr(params, starts, horizon, plan_limit, w0=w0, iterations=iterations,
                cost=PlanCost(Q=(0.0, 0.0, 0.0, 0.0), Qf=(100.0, 100.0, 1000.0, 100.0), r=1e-4))
    added = 0
    for states, forces in zip(plan.states, plan.forces):
        d = states.copy()
        d[:, 2] = wrap_angle(d[:, 2])
        V = np.einsum("ti,ij,tj->t", d, tree.S[0], d)
        inside = np.flatnonzero(V <= deep * tree.rho[0])
        if inside.size == 0 or inside[0] == 0 or np.any(np.abs(states[:inside[0] + 1, 0]) > params.x_threshold):
            continue
        e = int(inside[0])
        pairs.add(tree, states[:e + 1], forces[:e], 0, rho_init, entry_stride)
        added += 1
    return added


# ------------------------------------------------------------ the build
def _exclude_starts(tree: LQRTree, starts, margin: float) -> int:
    """Shrink every entry funnel that contains one of ``starts`` to ``margin`` times its cost-to-go there.

    The tree's policy follows only the funnel it selects for a start, so a failure tests that one; but
    once it shrinks, the start falls into the next containing funnel, often of a neighbouring node on
    the same kind of swing. Excluding a failing start from all of them at once makes the passes converge.
    Returns how many levels changed.
    """
    if len(starts) == 0:
        return 0
    idx = tree.entry_nodes()
    V = quadratic_forms(np.asarray(starts, dtype=np.float64), tree.x[idx], tree.S[idx])
    inside = V <= tree.rho[idx]
    new = tree.rho.copy()
    for col in np.flatnonzero(inside.any(axis=0)):
        new[idx[col]] = min(new[idx[col]], margin * V[inside[:, col], col].min())
    changed = int(np.sum(new < tree.rho))
    tree.rho = new
    return changed


def _draw_inside(tree: LQRTree, region, n: int, rng) -> np.ndarray:
    """``n`` states drawn uniformly from ``region`` and kept if inside some funnel (rejection sampling)."""
    kept, total = [], 0
    for _ in range(1000):
        draws = rng.uniform(region[0], region[1], size=(2 * n, 4))
        inside = draws[tree.contains(draws)]
        kept.append(inside)
        total += len(inside)
        if total >= n:
            return np.concatenate(kept)[:n]
    raise RuntimeError(f"the funnels hold too little of the region to draw {n} states inside them")


def build_tree(params: CartPoleParams, force_limit, region, seed, *, Q=(1.0, 1.0, 10.0, 1.0), R=10.0,
               n_consecutive: int = 100, batch_size: int = 100, max_rounds: int = 200, max_branches: int = 100,
               branches_per_round: int = 4, horizon: int = 1250, plan_force_fraction: float = 0.85,
               k_energy: float = 0.5, rho_init=None, entry_stride: int = 5, check_every: int = 5,
               goal_samples: int = 800, deep: float = 0.25, mirror: bool = True,
               backbone=(), backbone_horizon: int = 750, backbone_iterations: int = 60,
               final_batch: int = 1000, final_rounds: int = 0, final_margin: float = 0.99,
               progress=None) -> LQRTree:
    r"""Grow an LQR-tree for ``params`` under ``|F| <= force_limit`` that covers ``region``.

    Parameters
    ----------
    params : CartPoleParams
        The robot (and its track, ``params.x_threshold``).
    force_limit : float
        Actuator limit (N), > 0.
    region : array_like, shape (2, 4)
        ``(low, high)``: samples are drawn uniformly from this box of
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``; low < high.
    seed : int
        Seed of the one random generator the build draws from.
    Q, R
        LQR weights (cost form, per step) of the goal and of every TVLQR.
    n_consecutive : int
        Stop after this many consecutive samples in a funnel whose rollout succeeded.
    batch_size : int
        Samples per round (simulated as one batch).
    max_rounds, max_branches : int
        Budgets.
    branches_per_round : int
        New branches added per round at most.
    horizon : int
        Steps a rollout has to reach the goal funnel.
    plan_force_fraction : float
        The planner's force limit as a fraction of ``force_limit`` (the rest is
        left to the TVLQR), in (0, 1].
    k_energy : float
        The planner's energy gain (:func:`cartpole_course.energy.energy_shaping_policy`), > 0.
    rho_init : float, optional
        Level of new nodes, > 0 (default 4 times the goal's).
    entry_stride : int
        Every ``entry_stride``-th node of a branch is an entry node.
    check_every : int
        How often (steps) the planner's rollouts test whether they entered the tree.
    goal_samples : int
        Samples per round of :func:`goal_funnel`.
    deep : float
        The planner hands over to the tree only where :math:`V_j \le` ``deep`` :math:`\rho_j`, in (0, 1].
    mirror : bool
        Add every branch together with its mirror image :math:`(s, a) \to (-s, -a)` (the cart-pole is
        symmetric), which doubles the tree for no planning.
    backbone : sequence of states, shape (b, 4)
        Start states of trajectories planned by iLQR
        (:func:`cartpole_course.lqr_trees_plan.ilqr`, warm-started from the
        planner) before the rounds begin; default none (the planner alone does well
        on the cart-pole, see the chapter).
    backbone_horizon, backbone_iterations : int
        Their horizon (steps) and iLQR iterations, >= 1 each.
    final_batch, final_rounds : int
        After the rounds, up to ``final_rounds`` passes of falsification alone
        (default: none). A pass draws ``final_batch`` states from the region
        *inside* the funnels and runs them through the tree; each failure shrinks
        the funnels along its path, as in the rounds, and also every funnel that
        contains its start. The passes stop at the first one without a failure.
        (The stopping rule can pass a tree whose funnels still fail from a few
        per cent of their states; these passes test them with many more.)
    final_margin : float
        In (0, 1): a pass lowers each level to ``final_margin`` times the failing
        cost-to-go (the rounds use 0.99).
    progress : callable, optional
        Called as ``progress(round, tree, stats)`` after each round.

    Returns
    -------
    LQRTree
        With ``info`` recording the seed, region, budgets, rounds, samples,
        falsifying simulations, the consecutive count reached and wall times.
    """
    check_params(params)
    force_limit = _check_force_limit(force_limit)
    region = check_region(region)
    integer(seed, "seed", type_error=TypeError)
    for name, value, low in (("n_consecutive", n_consecutive, 1), ("batch_size", batch_size, 1),
                             ("max_rounds", max_rounds, 1), ("max_branches", max_branches, 0),
                             ("branches_per_round", branches_per_round, 1), ("horizon", horizon, 1),
                             ("entry_stride", entry_stride, 1), ("check_every", check_every, 1),
                             ("final_batch", final_batch, 1), ("final_rounds", final_rounds, 0)):
        integer(value, name, low)
    integer(goal_samples, "goal_samples", 1)
    integer(backbone_horizon, "backbone_horizon", 1)
    integer(backbone_iterations, "backbone_iterations", 1)
    _number_in(final_margin, "final_margin", 0.0, 1.0, high_open=True)
    _number_in(plan_force_fraction, "plan_force_fraction", 0.0, 1.0)
    _number_in(deep, "deep", 0.0, 1.0)
    _number_in(k_energy, "k_energy", 0.0, math.inf, high_open=True)
    if rho_init is not None:
        _number_in(rho_init, "rho_init", 0.0, math.inf, high_open=True)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be None or a callable progress(round, tree, stats), "
                        f"got {type(progress).__name__}")
    try:
        bb = np.asarray(backbone, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"backbone must be a sequence of states, shape (b, 4), got {type(backbone).__name__}") from exc
    if bb.size and (bb.ndim != 2 or bb.shape[1] != 4 or not np.all(np.isfinite(bb))):
        raise ValueError(f"backbone must be finite start states of shape (b, 4) = [x, x_dot, theta, theta_dot], "
                         f"got shape {bb.shape}")
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    Qd = np.asarray(Q, dtype=np.float64)
    K_goal, S_goal = goal_lqr(params, Qd, R)
    rho_goal, goal_sims = goal_funnel(params, K_goal, S_goal, force_limit, rng, n_samples=goal_samples)
    tree = LQRTree(params=params, force_limit=force_limit, Q=Qd, R=float(R), x=np.zeros((1, 4)), u=np.zeros(1),
                   K=K_goal[None], k=np.zeros(1), S=S_goal[None], rho=np.array([rho_goal]),
                   next=np.zeros(1, dtype=np.int64), ttg=np.zeros(1, dtype=np.int64),
                   branch=np.full(1, -1, dtype=np.int64), entry=np.ones(1, dtype=bool))
    rho_init = 4.0 * rho_goal if rho_init is None else float(rho_init)
    plan_limit = plan_force_fraction * force_limit
    planner = EnergyPlanner(params, plan_limit, pump=energy_shaping_policy(
        params, k_energy=k_energy, lqr_gain=K_goal, force_limit=plan_limit))
    pairs = _Mirrors(mirror)
    n_backbone = _add_backbone(tree, pairs, planner, backbone, backbone_horizon, backbone_iterations,
                               plan_force_fraction * force_limit, deep, rho_init, entry_stride)
    consecutive, best, sims, rounds, samples = 0, 0, 0, 0, 0
    history = []
    goal_time = time.perf_counter() - start
    stopped = False
    for rounds in range(1, max_rounds + 1):
        batch = rng.uniform(region[0], region[1], size=(batch_size, 4))
        run = run_tree(tree, batch, horizon, planner=planner, check_every=check_every, deep=deep)
        sims += batch_size
        covered = run.in_funnel & run.success
        for i, c in enumerate(covered):
            consecutive = consecutive + 1 if c else 0
            best = max(best, consecutive)
            if consecutive >= n_consecutive:
                samples += i + 1
                stopped = True
                break
        else:
            samples += batch_size
        shrunk = falsify(tree, run)
        added = 0
        if not stopped:
            grown = np.flatnonzero(~run.in_funnel & run.success & (run.entry_step > 0))
            picked = []
            for i in grown:
                if added >= branches_per_round or tree.n_branches >= max_branches:
                    break
                e = run.entry_step[i]
                start_i = run.plan_states[0, i]
                if any(np.abs(wrap_angle(start_i[2] - run.plan_states[0, p][2])) < 0.2
                       and abs(start_i[3] - run.plan_states[0, p][3]) < 0.5 for p in picked):
                    continue
                pairs.add(tree, run.plan_states[:e + 1, i], run.plan_forces[:e, i], int(run.entry_node[i]),
                          rho_init, entry_stride)
                picked.append(i)
                added += 1
        stats = {"round": rounds, "samples": samples, "in_funnel": float(run.in_funnel.mean()),
                 "success": float(run.success.mean()), "covered": float(covered.mean()), "shrunk": shrunk,
                 "added": added, "branches": tree.n_branches, "nodes": tree.n_nodes,
                 "consecutive": consecutive, "seconds": round(time.perf_counter() - start, 2)}
        history.append(stats)
        if progress is not None:
            progress(rounds, tree, stats)
        if stopped:
            break
    final, final_sims = [], 0
    for k in range(1, final_rounds + 1):
        states = _draw_inside(tree, region, final_batch, rng)
        run = run_tree(tree, states, horizon, planner=planner, check_every=check_every, deep=deep)
        final_sims += len(states)
        failures = int((~run.success).sum())
        shrunk = falsify(tree, run, margin=final_margin) + _exclude_starts(tree, states[~run.success], final_margin)
        final.append({"pass": k, "samples": len(states), "failures": failures, "shrunk": shrunk,
                      "seconds": round(time.perf_counter() - start, 2)})
        if failures == 0:
            break
    tree.info = {
        "seed": int(seed), "region": region.tolist(), "Q": Qd.tolist(), "R": float(R),
        "n_consecutive": n_consecutive, "batch_size": batch_size, "horizon": horizon,
        "plan_force_fraction": plan_force_fraction, "k_energy": k_energy, "rho_init": rho_init,
        "entry_stride": entry_stride, "check_every": check_every, "rho_goal": rho_goal,
        "deep": deep, "mirror": bool(mirror), "backbone": np.asarray(backbone, dtype=float).tolist(),
        "backbone_branches": n_backbone, "goal_simulations": goal_sims, "tree_simulations": sims, "rounds": rounds, "samples": samples,
        "converged": stopped, "best_consecutive": best,
        "final_batch": final_batch, "final_rounds": final_rounds, "final_margin": final_margin,
        "final_passes": final,
        "final_simulations": final_sims, "goal_seconds": round(goal_time, 2),
        "build_seconds": round(time.perf_counter() - start, 2), "history": history,
    }
    return tree
