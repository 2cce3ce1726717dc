r"""Which starting states can reach the upright in time under the force limit: trajectory optimisation.

A basin map counts a start as a success when the pole is upright, the cart
centred and both at rest for the last ``hold_steps`` steps of a run of
``steps`` steps, without the cart leaving the track. No controller can do that
from a start from which *no* force sequence within the limit does. To look for
one, :func:`reach_test` runs the batched iLQR planner
(:func:`cartpole_course.lqr_trees_plan.ilqr`) to the upright over
``steps - hold_steps`` steps from several warm starts (energy shaping with
different gains, and zero force), and checks each plan on the nonlinear model:

* the cart stays within the track at every step,
* the final state is within the basin tolerances, and
* the goal LQR, clamped to the limit, then holds it within them for
  ``hold_steps`` more steps.

A start passes if any warm start gives such a plan: that is a certificate, a
concrete trajectory. A start that fails every warm start is *evidence*, not
proof, that it is out of reach: iLQR is a local method and may miss a
trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_state, check_params
from ..control.basins import DEFAULT_TOL
from ..control.energy import energy_shaping_policy
from .plan import PlanCost, ilqr
from ..params import CartPoleParams
from ..system.simulate import linear_policy, simulate, wrap_angle

__all__ = ["ReachResult", "reach_test"]


@dataclass(frozen=True)
class ReachResult:
    """The outcome of :func:`reach_test` for each start.

    Attributes
    ----------
    reached : ndarray of bool, shape (n,)
        A plan that meets the basin criterion was found.
    error : ndarray, shape (n,)
        The best plan's worst final deviation in units of the tolerances
        (<= 1 inside the box), over the warm starts; inf if every plan left the track.
    warm_start : ndarray of int, shape (n,)
        Which warm start gave the best plan (index into ``warm_starts``).
    forces : ndarray, shape (n, steps - hold_steps)
        The best plan's forces (N).
    warm_starts : tuple of str
    """

    reached: np.ndarray
    error: np.ndarray
    warm_start: np.ndarray
    forces: np.ndarray
    warm_starts: tuple


def reach_test(params: CartPoleParams, states, steps: int, force_limit: float, goal_gain, *,
               hold_steps: int = 50, tol=DEFAULT_TOL, k_energies=(0.5, 1.0, 2.0), iterations: int = 80,
               cost: PlanCost = PlanCost(Q=(0.0, 0.0, 0.0, 0.0), Qf=(100.0, 100.0, 1000.0, 100.0), r=1e-4)):
    """Look for a force sequence within the limit that brings each start upright in time (see the module).

    Parameters
    ----------
    params : CartPoleParams
        The robot and its track (``x_threshold``).
    states : array_like, shape (n, 4)
        Starts ``[x, x_dot, theta, theta_dot]``.
    steps : int
        Length of the basin test (500 = 10 s); plans have ``steps - hold_steps`` steps.
    force_limit : float
        |F| limit (N).
    goal_gain : array_like, shape (4,)
        The balancing gain that holds the final state (:math:`a = K s`, clamped).
    hold_steps : int
    tol : array_like, shape (4,)
    k_energies : sequence of float
        Energy gains of the energy-shaping warm starts (one more warm start is zero force).
    iterations : int
        iLQR iterations per warm start.
    cost : PlanCost

    Returns
    -------
    ReachResult
    """
    check_params(params)
    s0 = as_state(states, name="states").reshape(-1, 4)
    N = int(steps) - int(hold_steps)
    if N < 1:
        raise ValueError(f"steps must exceed hold_steps, got steps={steps}, hold_steps={hold_steps}")
    tol = np.asarray(tol, dtype=np.float64)
    K = np.asarray(goal_gain, dtype=np.float64).reshape(4)
    names, warm = ["zero force"], [np.zeros((len(s0), N))]
    for kE in k_energies:
        pol = energy_shaping_policy(params, k_energy=kE, lqr_gain=K, force_limit=force_limit)
        roll = simulate(pol, s0, N, params, force_limit=force_limit)
        warm.append(np.arctanh(np.clip(roll.forces.T / force_limit, -0.995, 0.995)))
        names.append(f"energy shaping, k_E = {kE:g}")
    best_err = np.full(len(s0), np.inf)
    best_idx = np.full(len(s0), -1)
    best_forces = np.zeros((len(s0), N))
    for i, w0 in enumerate(warm):
        plan = ilqr(params, s0, N, force_limit, w0=w0, cost=cost, iterations=iterations)
        on_track = np.all(np.abs(plan.states[..., 0]) <= params.x_threshold, axis=1)
        hold = simulate(linear_policy(K), plan.states[:, -1], hold_steps, params, force_limit=force_limit)
        tail = hold.states.copy()
        tail[..., 2] = wrap_angle(tail[..., 2])
        err = np.max(np.abs(tail) / tol, axis=(0, 2))
        err = np.where(on_track & ~hold.left_track, err, np.inf)
        better = err < best_err
        best_err = np.where(better, err, best_err)
        best_idx = np.where(better, i, best_idx)
        best_forces[better] = plan.forces[better]
    return ReachResult(reached=best_err <= 1.0, error=best_err, warm_start=best_idx, forces=best_forces,
                       warm_starts=tuple(names))
