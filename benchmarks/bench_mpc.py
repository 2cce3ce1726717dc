"""Benchmark: MPC solve time per 50 Hz step, parametrized (DPP, built once) against rebuilt.

Runs receding-horizon MPC (N = 50, |F| <= 1) on the blog's robot and times
every QP solve (the exact shortcut is switched off, so every step solves).
The reference, measured in the same run on the same states: a cvxpy problem
built anew at every step with the state as a constant (what a script that
calls ``cp.Problem(...)`` inside its control loop does). Prints median and
maximum per configuration and the ratio rebuilt / parametrized.

    .venv/bin/python benchmarks/bench_mpc.py [--steps 250] [--rebuild-steps 40]
"""

import argparse
import os
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cartpole_course import CartPoleParams, simulate  # noqa: E402
from cartpole_course.lqr import upright_discrete_system  # noqa: E402
from cartpole_course.mpc import MPCController, solve_constrained_lqr  # noqa: E402

PARAMS = CartPoleParams.blog()
RS = np.diag([-5.0, -1.0, -5.0, -1.0])
RA = -1.0
N = 50
START = np.array([0.5, 0.0, 0.06, 0.0])  # inside the MPC basin: the run stays on the track


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=250, help="closed-loop steps per configuration")
    ap.add_argument("--rebuild-steps", type=int, default=40, help="states re-solved by the rebuilt problem")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # inaccurate-solution warnings of the slow baselines
    Ts, Ta = upright_discrete_system(PARAMS)

    configs = [
        ("cvxpy OSQP condensed (default)", dict(solver="OSQP", formulation="condensed")),
        ("cvxpy CLARABEL condensed", dict(solver="CLARABEL", formulation="condensed")),
        ("cvxpy OSQP sparse", dict(solver="OSQP", formulation="sparse")),
        ("cvxpy CLARABEL sparse", dict(solver="CLARABEL", formulation="sparse")),
        ("OSQP direct (condensed)", dict(backend="osqp")),
    ]
    print(f"MPC, N = {N}, |F| <= 1, terminal reward 'lqr', {args.steps} steps from {START.tolist()}")
    print(f"{'configuration':34s} {'median ms':>10s} {'max ms':>8s}")
    medians, states = {}, None
    for name, kw in configs:
        c = MPCController(Ts, Ta, RS, RA, N, 1.0, terminal_reward="lqr", shortcut=False, **kw)
        r = simulate(c, START, args.steps, PARAMS, force_limit=1.0)
        t = np.array(c.solve_times[1:]) * 1e3  # the first solve compiles the problem
        medians[name] = np.median(t)
        print(f"{name:34s} {np.median(t):10.2f} {t.max():8.2f}   first solve {1e3 * c.solve_times[0]:.1f} ms"
              f"{'   LEFT THE TRACK' if r.left_track else ''}")
        states = r.states[:-1] if states is None else states

    print(f"\nRebuilt at every step (solve_constrained_lqr: a new cvxpy problem with the state as a "
          f"constant), {args.rebuild_steps} states of the same run:")
    for name, solver, formulation in [("cvxpy OSQP condensed (default)", "OSQP", "condensed"),
                                      ("cvxpy CLARABEL sparse", "CLARABEL", "sparse")]:
        times = []
        for s in states[:: max(1, len(states) // args.rebuild_steps)][: args.rebuild_steps]:
            sol = solve_constrained_lqr(Ts, Ta, RS, RA, s, N, 1.0, terminal_reward="lqr", solver=solver,
                                        formulation=formulation)
            times.append(sol.solve_time)  # build + canonicalise + solve
        t = np.array(times) * 1e3
        print(f"{name:34s} {np.median(t):10.2f} {t.max():8.2f}   ratio rebuilt / parametrized "
              f"= {np.median(t) / medians[name]:.1f}x")

    sol = solve_constrained_lqr(Ts, Ta, RS, RA, START, 200, 1.0)
    print(f"\nOpen loop N = 200 (CLARABEL sparse, built and solved once): {1e3 * sol.solve_time:.0f} ms")
    print("50 Hz budget: 20 ms per step; goal: median < 5 ms at N = 50.")


if __name__ == "__main__":
    main()
