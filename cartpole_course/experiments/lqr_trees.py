"""The LQR-trees chapter's study: the chapter's tree, its basins beside the other controllers', robustness,
verification and reachability.

``python -m cartpole_course.experiments lqr_trees --full`` writes ``results/lqr_trees/``:

* ``tree.npz``: the tree (:meth:`cartpole_course.lqr_trees.LQRTree.save`), built for the blog's robot
  with |F| <= 1 N by :func:`cartpole_course.lqr_trees.build_tree` (seed 0);
* ``basins.npz``: basin maps on the actuator-limits chapter's grid (theta in [-pi, pi], theta_dot in
  [-8, 8], x = x_dot = 0, the +-2.4 m track) after 500 and 1500 steps, for the tree, energy shaping
  with the LQR switch, unconstrained and clamped LQR, and which grid states lie in a funnel;
* ``robust.npz``: the tree and energy shaping on robots with the pole mass or length changed by
  +-10 % (both designed for the nominal robot);
* ``verify.npz``: fresh states drawn in the tree's funnels and whether the tree brings them up;
* ``reach.npz``: trajectory optimisation (:func:`cartpole_course.lqr_trees_reach.reach_test`) on a
  coarse grid: can the upright be reached within the 10 s basin test at all?
* ``mpc.npz``: the actuator-limits chapter's MPC (N = 50, terminal reward) and the tree on that
  chapter's local window (|theta| <= 0.2 rad, |theta_dot| <= 0.8 rad/s, 11 x 11), 10 s;
* ``variant.npz``: report 003's variant (:mod:`cartpole_course.lqr_trees_variant`) on Gymnasium's
  robot with an unlimited continuous force: steps to within 0.01 of the origin on the report's grid
  (theta in [-pi/2, pi/2]; theta_dot in [-100, 100] read as deg/s and as rad/s) for the origin's LQR
  alone, the nearest control point's gain, and the variant with a discrete design and with the affine term.

``python -m cartpole_course.experiments energy_reach --full`` writes ``results/energy_reach/energy.npz``:
the range of the pole's energy that any force sequence within 1 N reaches from each state of the basin
grid within 450 steps (the 10 s test less its last second) and 1450 steps
(:func:`cartpole_course.lqr_trees_energy.energy_reach`), by dynamic programs on grids of 100 to 1600
points a side, and which starts that rules out.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..control.basins import DEFAULT_TOL, basin_of_attraction
from ..control.energy import energy_shaping_policy
from ..control.lqr import finite_horizon_lqr, upright_discrete_system
from ..lqr_trees.variant import NearestPointPolicy, control_points, convergence_step, point_gains
from ..lqr_trees import LQRTree, build_tree
from ..lqr_trees.reach import reach_test
from ..params import CartPoleParams
from ..system.simulate import linear_policy, simulate, wrap_angle
from . import limits
from ._study import Budget, Check, study

__all__ = ["PARAMS", "FORCE_LIMIT", "REGION", "BUILD", "blog_gain", "energy_policy", "grid", "basin_map",
           "controllers", "VARIANTS", "VARIANT", "MPC_WINDOW", "variant_params", "variant_controllers",
           "variant_grid", "variant_steps", "mpc_controller", "mpc_window", "VERIFY_STEPS", "energy_rungs"]

PARAMS = CartPoleParams.blog()
FORCE_LIMIT = 1.0
#: Where the build draws its samples: the basin grid's rectangle, with a thin slab in x and x_dot.
REGION = ((-0.05, -0.05, -math.pi, -8.0), (0.05, 0.05, math.pi, 8.0))
#: build_tree's options for the chapter's tree (beyond params, force limit, region and seed): rounds until
#: 100 consecutive samples are covered (it takes 83), then falsification passes of 1000 states inside the
#: funnels until one has no failure.
BUILD = {"max_rounds": 200, "max_branches": 200, "batch_size": 100, "n_consecutive": 100,
         "final_batch": 1000, "final_rounds": 60, "final_margin": 0.5}
#: How long the verification runs the tree from a state in a funnel: the rounds' horizon (1250 steps for a
#: branch to reach the goal's funnel), then 15 s for the goal's LQR to settle within the tolerances.
VERIFY_STEPS = 2000
#: Robots for the robustness test: (label, field, factor).
VARIANTS = (("pole mass -10 %", "mass_pole", 0.9), ("pole mass +10 %", "mass_pole", 1.1),
            ("pole length -10 %", "length", 0.9), ("pole length +10 %", "length", 1.1))


#: Report 003's variant: its robot (Gymnasium's, no force limit; the track is taken as unbounded), its
#: control points (20 random points around the origin, and a wider set), its grid and its measure.
VARIANT = {"n_points": 20, "seed": 0, "near": ((-0.3, 0.3), (-1.0, 1.0)), "wide": ((-math.pi / 2, math.pi / 2),
           (-2.0, 2.0)), "theta": (-math.pi / 2, math.pi / 2), "theta_dot": (-100.0, 100.0), "steps": 500,
           "eps": 0.01, "x_threshold": 1e6}
#: The actuator-limits chapter's MPC window and grid.
MPC_WINDOW = {**limits.WINDOW, "horizon": 50}  # the actuator-limits chapter's window and horizon


def variant_params():
    """Gymnasium's robot for report 003's variant, with a track so long that it never ends (1e6 m)."""
    return CartPoleParams(x_threshold=VARIANT["x_threshold"])


def variant_controllers(params=None):
    """Report 003's controllers: {name: (points (M, 2), gains (M, 4 or 5))} (see ``variant.npz``)."""
    g = CartPoleParams() if params is None else params
    near = control_points(VARIANT["n_points"], VARIANT["seed"], *VARIANT["near"])
    wide = control_points(VARIANT["n_points"], VARIANT["seed"], *VARIANT["wide"])
    K_near = point_gains(g, near)
    return {"lqr": (near[:1], K_near[:1]), "near": (near, K_near), "wide": (wide, point_gains(g, wide)),
            "near_discrete": (near, point_gains(g, near, method="discrete")),
            "near_affine": (near, point_gains(g, near, method="affine"))}


def variant_grid(n, reading):
    """Report 003's grid: theta (n,) in rad and theta_dot (n,) in rad/s, with its +-100 read as ``reading``."""
    th = np.linspace(*VARIANT["theta"], n)
    om = np.linspace(*VARIANT["theta_dot"], n)
    return th, (np.deg2rad(om) if reading == "deg" else om)


def variant_steps(points, gains, theta, theta_dot, steps=None):
    """Steps to ``|(theta, theta_dot)| < eps`` and to ``|s| < eps`` (-1: never), each shape (m, k), int."""
    T, O = np.meshgrid(theta, theta_dot, indexing="ij")
    s0 = np.stack([0 * T, 0 * T, T, O], axis=-1)
    with np.errstate(over="ignore", invalid="ignore"):
        roll = simulate(NearestPointPolicy(points, gains), s0, VARIANT["steps"] if steps is None else steps,
                        variant_params())
        angle = convergence_step(roll.states, VARIANT["eps"], components=(2, 3))
        full = convergence_step(roll.states, VARIANT["eps"])
    return angle, full


def mpc_controller():
    """The actuator-limits chapter's MPC (:func:`cartpole_course.experiments.limits.mpc_controller`)."""
    return limits.mpc_controller()


def mpc_window():
    """The MPC window's grid: ``(theta (n,), theta_dot (n,))``, the actuator-limits study's."""
    return limits.window(MPC_WINDOW["n"])


def blog_gain(params=PARAMS):
    """The limits chapter's LQR gain: the blog's weights diag(5, 1, 5, 1), R = 1, converged recursion."""
    Ts, Ta = upright_discrete_system(params)
    return finite_horizon_lqr(Ts, Ta, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 2000)[0]


def energy_policy(params=PARAMS):
    """The swing-up chapter's energy shaping with the LQR switch, package defaults, |F| <= 1 N."""
    return energy_shaping_policy(params, lqr_gain=blog_gain(params), force_limit=FORCE_LIMIT)


def grid(n):
    """The actuator-limits chapter's grid: ``(theta (n,), theta_dot (n,))``."""
    return np.linspace(-math.pi, math.pi, n), np.linspace(-8.0, 8.0, n)


def basin_map(policy_factory, n, steps, params=PARAMS, force_limit=FORCE_LIMIT, chunks=4):
    """Success map (n, n) of ``policy_factory()`` on the grid, simulated in ``chunks`` blocks of angles.

    A fresh policy per block (the tree's policy keeps per-rollout memory).
    """
    th, om = grid(n)
    out = [basin_of_attraction(policy_factory(), th[idx], om, params, steps=steps, force_limit=force_limit).success
           for idx in np.array_split(np.arange(n), chunks)]
    return np.concatenate(out)


def controllers(tree):
    """The compared controllers, as factories of fresh policies, and their force limits."""
    K = blog_gain()
    return {"tree": (lambda: tree.policy, FORCE_LIMIT), "energy": (energy_policy, FORCE_LIMIT),
            "lqr": (lambda: linear_policy(K), None), "clamped": (lambda: linear_policy(K), FORCE_LIMIT)}


def _in_funnel(tree, n):
    th, om = grid(n)
    T, O = np.meshgrid(th, om, indexing="ij")
    return tree.contains(np.stack([0 * T, 0 * T, T, O], axis=-1))


def _converges(policy, states, steps, params=PARAMS, tol=(0.1, 0.1, 0.05, 0.1), hold=50):
    roll = simulate(policy, states, steps, params, force_limit=FORCE_LIMIT)
    tail = roll.states[-(hold + 1):].copy()
    tail[..., 2] = wrap_angle(tail[..., 2])
    return ~roll.left_track & np.all(np.abs(tail) <= np.asarray(tol), axis=(0, -1))


def tree_prefix_checks(stored_tree, rebuilt) -> list:
    """A rebuilt tree's first rounds against the stored tree's first nodes: floats within a tolerance, links exactly."""
    n = rebuilt.n_nodes
    why = ("TVLQR's Riccati equations integrated backwards along each branch in float64 (gains of condition "
           "~1e5): BLAS kernels of other CPUs change the last bits; measured at most 3e-8 relative under the "
           "foreign-CPU mode, against 1e-6 allowed")
    checks = [Check.close(f"rebuilt tree, first rounds: node array {name}", getattr(stored_tree, name)[:n],
                          getattr(rebuilt, name), rtol=1e-6, atol=1e-9, why=why) for name in ("x", "u", "K", "S")]
    checks.append(Check("rebuilt tree, first rounds: each node's parent (next)", stored_tree.next[:n], rebuilt.next,
                        why="the links are integers, decided by whether sampled starts fail; a start would have "
                            "to lie within rounding of a funnel's edge to flip one"))
    return checks


def _verify(stored):
    cfg = stored.summary["config"]
    tree = LQRTree.load(stored.file("tree.npz"))
    checks = []
    # the first 2 rounds, without the final passes (they change only the levels rho, not compared here)
    again = build_tree(PARAMS, FORCE_LIMIT, REGION, cfg["seed"], **{**cfg["build"], "max_rounds": 2, "final_rounds": 0})
    n = again.n_nodes
    checks += tree_prefix_checks(tree, again)
    n_grid, row = cfg["grid"], cfg["grid"] // 4
    th, om = grid(n_grid)
    b = basin_of_attraction(tree.policy, th[row:row + 1], om, PARAMS, steps=500, force_limit=FORCE_LIMIT)
    checks.append(Check.within(
        f"tree basin, 500 steps, theta row {row}: share of the stored outcomes recomputed",
        float(np.mean(stored.arrays("basins")["tree_500"][row] == b.success[0])), 0.95, 1.0,
        why="a basin's edge is chaotic: a start next to it can go either way after a last-bit difference; "
            "at most 5 of 101 starts of a row may change"))
    n_v = cfg["variant_grid"]
    th, om = variant_grid(n_v, "deg")
    pts, gains = variant_controllers()["near"]
    angle, _ = variant_steps(pts, gains, th[n_v // 3:n_v // 3 + 1], om)
    checks.append(Check.close(f"report 003 variant, deg/s reading, theta row {n_v // 3}",
                              stored.arrays("variant")["deg_near_angle"][n_v // 3], angle[0], rtol=1e-6, atol=1e-9,
                              why="short linear-feedback rollouts in float64; rounding ~1e-15 grows little"))
    return checks


@study("lqr_trees", chapter="ch-lqr-trees", verify=_verify,
       book=Budget(seeds=1, extra={"grid": 31, "robust_grid": 15, "verify_samples": 100, "reach_grid": 5,
                                   "reach_iterations": 20, "build": {**BUILD, "max_rounds": 10, "final_rounds": 2},
                                   "variant_grid": 21, "mpc": False}),
       full=Budget(seeds=1, extra={"grid": 101, "robust_grid": 51, "verify_samples": 3000, "reach_grid": 15,
                                   "reach_iterations": 40, "build": BUILD,
                                   "variant_grid": 101, "mpc": True}))
def run(budget: Budget, out) -> dict:
    """The chapter's LQR-tree (|F| <= 1 N, blog's robot): build, basins, robustness, verification, reach."""
    n, seed = budget["grid"], 0
    timings = {}
    t0, c0 = time.perf_counter(), time.process_time()
    tree = build_tree(PARAMS, FORCE_LIMIT, REGION, seed, **budget["build"])
    timings["build_wall"], timings["build_cpu"] = time.perf_counter() - t0, time.process_time() - c0
    tree.save(out / "tree.npz")

    maps = {"in_funnel": _in_funnel(tree, n)}
    for name, (factory, limit) in controllers(tree).items():
        for steps in (500, 1500):
            t0 = time.perf_counter()
            maps[f"{name}_{steps}"] = basin_map(factory, n, steps, force_limit=limit)
            timings[f"basin_{name}_{steps}"] = time.perf_counter() - t0
    np.savez_compressed(out / "basins.npz", **maps)

    rn = budget["robust_grid"]
    robust = {}
    for label, fld, factor in VARIANTS:
        p = PARAMS.replace(**{fld: getattr(PARAMS, fld) * factor})
        for name, factory in (("tree", lambda: tree.policy), ("energy", energy_policy)):
            robust[f"{fld}_{factor}_{name}"] = basin_map(factory, rn, 1500, params=p)
    for name, factory in (("tree", lambda: tree.policy), ("energy", energy_policy)):
        robust[f"nominal_{name}"] = basin_map(factory, rn, 1500)
    np.savez_compressed(out / "robust.npz", **robust)

    rng = np.random.default_rng(12345)
    draws = rng.uniform(REGION[0], REGION[1], size=(20 * budget["verify_samples"], 4))
    inside = draws[tree.contains(draws)][:budget["verify_samples"]]
    ok = _converges(tree.policy, inside, VERIFY_STEPS)
    np.savez_compressed(out / "verify.npz", states=inside, converged=ok)

    th, om = grid(budget["reach_grid"])
    T, O = np.meshgrid(th, om, indexing="ij")
    starts = np.stack([0 * T, 0 * T, T, O], axis=-1).reshape(-1, 4)
    t0 = time.perf_counter()
    reach = reach_test(PARAMS, starts, 500, FORCE_LIMIT, tree.K[0], iterations=budget["reach_iterations"])
    timings["reach"] = time.perf_counter() - t0
    tree_ok = _converges(tree.policy, starts, 500)
    energy_ok = _converges(energy_policy(), starts, 500)
    np.savez_compressed(out / "reach.npz", reached=reach.reached, error=reach.error, warm_start=reach.warm_start,
                        tree=tree_ok, energy=energy_ok, starts=starts)

    if budget["mpc"]:
        t0 = time.perf_counter()
        wth, wom = mpc_window()
        ctl = mpc_controller()
        mpc_ok = basin_of_attraction(ctl, wth, wom, PARAMS, steps=500, force_limit=FORCE_LIMIT,
                                     vectorized=False).success
        timings["mpc_window"] = time.perf_counter() - t0
        tree_win = basin_of_attraction(tree.policy, wth, wom, PARAMS, steps=500, force_limit=FORCE_LIMIT).success
        np.savez_compressed(out / "mpc.npz", mpc=mpc_ok, tree=tree_win, theta=wth, theta_dot=wom,
                            fallbacks=np.array(ctl.n_fallback))

    nv = budget["variant_grid"]
    t0 = time.perf_counter()
    variant = {}
    ctls = variant_controllers()
    for reading, names in (("deg", ("lqr", "near", "wide", "near_discrete", "near_affine")),
                           ("rad", ("lqr", "near"))):
        th_v, om_v = variant_grid(nv, reading)
        for name in names:
            angle, full = variant_steps(*ctls[name], th_v, om_v)
            variant[f"{reading}_{name}_angle"] = angle.astype(np.int16)
            variant[f"{reading}_{name}_full"] = full.astype(np.int16)
    for name, (pts, gains) in ctls.items():
        variant[f"points_{name}"], variant[f"gains_{name}"] = pts, gains
    np.savez_compressed(out / "variant.npz", **variant)
    timings["variant"] = time.perf_counter() - t0

    metrics = {f"area_{k}": float(v.mean()) for k, v in maps.items()}
    metrics.update({"branches": tree.n_branches, "nodes": tree.n_nodes, "entry_nodes": int(tree.entry.sum()),
                    "rho_goal": tree.info["rho_goal"], "rounds": tree.info["rounds"],
                    "samples": tree.info["samples"], "converged": tree.info["converged"],
                    "best_consecutive": tree.info["best_consecutive"],
                    "falsifying_simulations": tree.info["goal_simulations"] + tree.info["tree_simulations"],
                    "verify_in_funnel": int(len(inside)), "verify_converged": float(ok.mean()),
                    "reach_fraction": float(reach.reached.mean()),
                    "robust": {k: float(v.mean()) for k, v in robust.items()},
                    "seconds": {k: round(v, 1) for k, v in timings.items()}})
    config = {"seed": seed, "grid": n, "robust_grid": rn, "region": [list(r) for r in REGION],
              "force_limit": FORCE_LIMIT, "build": budget["build"], "variants": [list(v) for v in VARIANTS],
              "verify_samples": budget["verify_samples"], "reach_grid": budget["reach_grid"],
              "variant_grid": nv, "variant": VARIANT, "mpc_window": MPC_WINDOW if budget["mpc"] else None}
    return {"config": config, "seeds": [seed], "metrics": metrics}


# ------------------------------------------------------------------ energy_reach
def energy_rungs(stored_or_budget) -> list:
    """The dynamic programs of the study: (grid size, steps, omega_max, key)."""
    return [(int(n), int(steps), float(om), f"{n}_{steps}_{om:g}") for n, steps, om in stored_or_budget["rungs"]]


def _energy_run(n, steps, omega_max):
    from ..lqr_trees.energy import energy_reach

    return energy_reach(PARAMS, FORCE_LIMIT, steps, n_theta=n, n_theta_dot=n, omega_max=omega_max)


def _on_grid(result, n_grid):
    th, om = grid(n_grid)
    T, O = np.meshgrid(th, om, indexing="ij")
    upper, lower = result.bounds(T, O)
    return upper, lower, result.out_of_reach(T, O)


def _verify_energy(stored):
    n, steps, om, key = energy_rungs(stored.budget)[0]
    upper, lower, _ = _on_grid(_energy_run(n, steps, om), stored.summary["config"]["grid"])
    a = stored.arrays("energy")
    why = ("a dynamic program of maxima and minima over an interpolant: max/min are exact, and the interpolation's "
           "rounding (~1e-15 per step) adds up over the steps; 1e-9 relative is far below the bounds' own "
           "grid error")
    return [Check.close(f"energy DP {n} x {n}, {steps} steps: upper bound on the grid", a[f"upper_{key}"], upper,
                        rtol=1e-9, atol=1e-12, why=why),
            Check.close(f"energy DP {n} x {n}, {steps} steps: lower bound on the grid", a[f"lower_{key}"], lower,
                        rtol=1e-9, atol=1e-12, why=why)]


@study("energy_reach", chapter="ch-lqr-trees", verify=_verify_energy,
       book=Budget(seeds=1, extra={"grid": 31, "rungs": [[60, 50, 14.0], [100, 50, 14.0]]}),
       full=Budget(seeds=1, extra={"grid": 101, "rungs": [[100, 450, 14.0], [200, 450, 14.0], [400, 450, 14.0],
                                                          [800, 450, 14.0], [1600, 450, 14.0], [400, 450, 18.0],
                                                          [400, 1450, 14.0]]}))
def run_energy(budget: Budget, out) -> dict:
    """The pole's energy range reachable under |F| <= 1 N (blog's robot) within 9 s and 29 s, by dynamic
    programming on grids of several sizes, and on the basin grid which starts it rules out."""
    n_grid = budget["grid"]
    arrays, metrics = {}, {"out_of_reach": {}, "seconds": {}, "hanging_upper": {}}
    for n, steps, om, key in energy_rungs(budget):
        t0 = time.perf_counter()
        res = _energy_run(n, steps, om)
        metrics["seconds"][key] = round(time.perf_counter() - t0, 1)
        upper, lower, out_ = _on_grid(res, n_grid)
        arrays[f"upper_{key}"], arrays[f"lower_{key}"], arrays[f"out_{key}"] = upper, lower, out_
        metrics["out_of_reach"][key] = float(out_.mean())
        metrics["hanging_upper"][key] = float(res.bounds(math.pi, 0.0)[0])
    np.savez_compressed(out / "energy.npz", **arrays)
    from ..lqr_trees.energy import tolerance_energies

    w_lo, w_hi = tolerance_energies(PARAMS)
    metrics["tolerance_energies"] = [w_lo, w_hi]
    config = {"grid": n_grid, "rungs": [list(r[:3]) for r in energy_rungs(budget)], "force_limit": FORCE_LIMIT,
              "params": "CartPoleParams.blog()", "tolerances": list(DEFAULT_TOL)}
    return {"config": config, "seeds": [], "metrics": metrics}
