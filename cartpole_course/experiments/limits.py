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
[θ index, θ̇ index], ``fallbacks`` (n,) per row, ``line_theta`` (m,),
``line_success`` (m,).
"""

from __future__ import annotations

import numpy as np

from ..basins import basin_of_attraction
from ..lqr import upright_discrete_system
from ..mpc import MPCController
from ..params import CartPoleParams
from ._study import Budget, Check, study

__all__ = ["BASIN_STEPS", "FORCE_LIMIT", "LINE_END", "LINE_STEP", "WINDOW", "mpc_controller", "mpc_line_state",
           "mpc_row", "window"]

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
    """One row of the map, a new MPC: (success (k,) bool, the MPC's fallbacks)."""
    ctl = mpc_controller()
    basin = basin_of_attraction(ctl, [float(theta)], theta_dot, PARAMS, steps=BASIN_STEPS,
                                force_limit=FORCE_LIMIT, vectorized=False)
    return basin.success[0], ctl.n_fallback


def mpc_line_state(theta: float) -> bool:
    """Whether the MPC (a new one) recovers from rest at angle theta (rad)."""
    return bool(mpc_row(theta, [0.0])[0][0])


def _verify(stored):
    """The middle row of the map (θ = 0) and the line's states next to its edge, recomputed."""
    a = stored.arrays("mpc")
    mid = len(a["theta"]) // 2
    row, _ = mpc_row(a["theta"][mid], a["theta_dot"])
    edge = int(np.argmin(a["line_success"])) if not a["line_success"].all() else len(a["line_success"])
    near = [i for i in (edge - 1, edge) if 0 <= i < len(a["line_theta"])]
    line = np.array([mpc_line_state(a["line_theta"][i]) for i in near])
    return [Check(f"the map's row theta = {a['theta'][mid]:g} rad", a["success"][mid], row),
            Check("the line's two states at its edge", a["line_success"][near], line)]


@study("limits_mpc", chapter="ch-limits", verify=_verify,
       book=Budget(seeds=1, extra={"n": 5, "line_end": 0.03}),
       full=Budget(seeds=1, extra={"n": WINDOW["n"], "line_end": LINE_END}))
def run(budget: Budget, out) -> dict:
    """The MPC's basin on the chapter's window, row by row, and on the line from rest."""
    theta, theta_dot = window(int(budget["n"]))
    rows = [mpc_row(t, theta_dot) for t in theta]
    success = np.stack([r[0] for r in rows])
    fallbacks = np.array([r[1] for r in rows])
    line_theta = np.arange(0.0, float(budget["line_end"]) + LINE_STEP / 2, LINE_STEP)
    line_success = np.array([mpc_line_state(t) for t in line_theta])
    np.savez_compressed(out / "mpc.npz", theta=theta, theta_dot=theta_dot, success=success, fallbacks=fallbacks,
                        line_theta=line_theta, line_success=line_success)
    first_fail = int(np.argmax(~line_success)) if (~line_success).any() else len(line_success)
    edge = float(line_theta[first_fail - 1]) if first_fail else 0.0  # as BasinResult.edge
    return {"config": {"window": dict(WINDOW), "horizon": 50, "steps": BASIN_STEPS, "force_limit": FORCE_LIMIT,
                       "params": "CartPoleParams.blog()", "line_step": LINE_STEP, "line_end": float(budget["line_end"]),
                       "controller": "MPCController(N=50, terminal_reward='lqr', backend='osqp'), a new one per row"},
            "seeds": [], "metrics": {"area_fraction": float(success.mean()), "fallbacks": int(fallbacks.sum()),
                                     "line_edge_rad": edge}}
