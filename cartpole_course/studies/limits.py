"""The actuator-limits chapter's stored study: the MPC's basin, on its window and on the line from rest.

``limits_mpc`` maps the basin of the chapter's MPC (N = 50, the LQR terminal reward,
|F| <= 1 N, the blog's robot, 500 steps) on the window |θ| <= 0.2 rad,
|θ̇| <= 0.8 rad/s, and on the line θ̇ = 0 from rest. The MPC solves a QP per
state and step in a Python loop, some 20 s for the whole map on this machine, so
the chapter loads the map and recomputes one row of it.

Each row of the grid (one θ) and each state of the line is simulated with a new
controller, so OSQP's warm start never carries from one row to another and any
row can be recomputed alone, exactly.

Files: ``mpc.npz`` with ``theta`` (n,), ``theta_dot`` (n,), ``success`` (n, n)
[θ index, θ̇ index], ``left_track`` (n, n), ``final_states`` (n, n, 4),
``fallbacks`` (n,) per row, ``line_theta`` (m,), ``line_success`` (m,).
:func:`stored_basin` turns them back into a :class:`~cartpole_course.basins.BasinResult`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.basins import basin_of_attraction
from ..control.lqr import upright_discrete_system
from ..control.mpc import MPCController
from ..params import CartPoleParams
from ..stored.control import mpc_basin as stored_basin
from ._study import Budget, Check, size, study
from ._tasks import run_tasks, task

__all__ = ["BASIN_STEPS", "FORCE_LIMIT", "LINE_END", "LINE_STEP", "WINDOW", "mpc_controller", "mpc_line_state",
           "mpc_row", "stored_basin", "window"]


@dataclass(frozen=True, kw_only=True)
class MpcBasinBudget(Budget):
    """limits_mpc's size: the window's grid and the line from rest."""

    n: int = size()
    """Points per side of the window's grid."""
    line_end: float = size("number", least=0)
    """The line from rest runs over theta in [0, line_end] (rad)."""


PARAMS = CartPoleParams.blog()
FORCE_LIMIT = 1.0  # N, the blog's actuator limit
WINDOW = {"n": 11, "theta": 0.2, "theta_dot": 0.8}  # the grid: n x n over |theta| <= 0.2 rad, |theta_dot| <= 0.8 rad/s

BASIN_STEPS = 500  # 10 s at 50 Hz, as every basin of the chapter
LINE_STEP, LINE_END = 0.005, 0.12  # the line from rest: theta = 0, 0.005, ..., 0.12 rad


def mpc_controller() -> MPCController:
    """The chapter's MPC, a new one: N = 50, the LQR terminal reward, the blog's weights, OSQP on the condensed QP."""
    Ts, Ta = upright_discrete_system(PARAMS)
    return MPCController(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 50, FORCE_LIMIT, terminal_reward="lqr",
                         on_infeasible="clip", backend="osqp")


def window(n: int) -> tuple:
    """The window's grid, n x n: (theta (n,), theta_dot (n,))."""
    return (np.linspace(-WINDOW["theta"], WINDOW["theta"], n),
            np.linspace(-WINDOW["theta_dot"], WINDOW["theta_dot"], n))


def mpc_row(theta: float, theta_dot) -> tuple:
    """One row of the map, a new MPC: (its BasinResult, 1 x k, and the MPC's fallbacks)."""
    ctl = mpc_controller()
    basin = basin_of_attraction(ctl, [float(theta)], theta_dot, PARAMS, steps=BASIN_STEPS,
                                force_limit=FORCE_LIMIT, vectorized=False)
    return basin, ctl.n_fallback


def mpc_line_state(theta: float) -> bool:
    """Whether the MPC (a new one) recovers from rest at angle theta (rad)."""
    return bool(mpc_row(theta, [0.0])[0].success[0, 0])


def _verify(stored):
    """The middle row of the map (θ = 0) and the line's states next to its edge, recomputed."""
    a = stored.arrays("mpc")
    mid = len(a["theta"]) // 2
    row, _ = mpc_row(a["theta"][mid], a["theta_dot"])
    edge = int(np.argmin(a["line_success"])) if not a["line_success"].all() else len(a["line_success"])
    near = [i for i in (edge - 1, edge) if 0 <= i < len(a["line_theta"])]
    line = np.array([mpc_line_state(a["line_theta"][i]) for i in near])
    return [Check(f"the map's row theta = {a['theta'][mid]:g} rad: success", a["success"][mid], row.success[0],
                  why="a discrete outcome of a stable closed loop: each start of this row ends either held "
                      "inside the tolerance box or outside the window, far from its edge"),
            Check.close(f"the map's row theta = {a['theta'][mid]:g} rad: final states", a["final_states"][mid],
                        row.final_states[0], atol=1e-5,
                        why="OSQP solves each step's QP to its own tolerance (1e-5 scale), and its iterates' last "
                            "bits depend on the BLAS; the closed loop is stable, so the differences contract "
                            "(measured 1.5e-7 under the foreign-CPU mode)"),
            Check("the line's two states at its edge", a["line_success"][near], line,
                  why="success or failure of the two states that bracket the edge, stored as booleans; they are "
                      "a line step (0.0005 rad) apart, far wider than the solver's tolerance")]


@study("limits_mpc", chapter="ch-limits", verify=_verify,
       book=MpcBasinBudget(seeds=1, n=5, line_end=0.03),
       full=MpcBasinBudget(seeds=1, n=WINDOW["n"], line_end=LINE_END))
def run(budget: MpcBasinBudget, out) -> dict:
    """The MPC's basin on the chapter's window, row by row, and on the line from rest."""
    theta, theta_dot = window(budget.n)
    rows = run_tasks([task(mpc_row, t, theta_dot) for t in theta], "rows of the window")
    success = np.concatenate([r.success for r, _ in rows])
    left_track = np.concatenate([r.left_track for r, _ in rows])
    final_states = np.concatenate([r.final_states for r, _ in rows])
    fallbacks = np.array([f for _, f in rows])
    line_theta = np.arange(0.0, budget.line_end + LINE_STEP / 2, LINE_STEP)
    line_success = np.array(run_tasks([task(mpc_line_state, t) for t in line_theta], "states of the line"))
    np.savez_compressed(out / "mpc.npz", theta=theta, theta_dot=theta_dot, success=success, left_track=left_track,
                        final_states=final_states, fallbacks=fallbacks,
                        line_theta=line_theta, line_success=line_success)
    first_fail = int(np.argmax(~line_success)) if (~line_success).any() else len(line_success)
    edge = float(line_theta[first_fail - 1]) if first_fail else 0.0  # as BasinResult.edge
    first = rows[0][0]
    return {"config": {"window": dict(WINDOW), "horizon": 50, "steps": BASIN_STEPS, "force_limit": FORCE_LIMIT,
                       "hold_steps": int(first.hold_steps), "tol": np.asarray(first.tol).tolist(),
                       "params": "CartPoleParams.blog()", "line_step": LINE_STEP, "line_end": budget.line_end,
                       "controller": "MPCController(N=50, terminal_reward='lqr', backend='osqp'), a new one per row"},
            "seeds": [], "metrics": {"area_fraction": float(success.mean()), "fallbacks": int(fallbacks.sum()),
                                     "line_edge_rad": edge}}
