"""The LQR-trees chapter's study: the chapter's tree, its basins beside the other controllers', robustness,
verification and reachability.

``python -m cartpole_course.studies lqr_trees --full`` writes ``results/lqr_trees/``:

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

``python -m cartpole_course.studies energy_reach --full`` writes ``results/energy_reach/energy.npz``:
the range of the pole's energy that any force sequence within 1 N reaches from each state of the basin
grid within 450 steps (the 10 s test less its last second) and 1450 steps
(:func:`cartpole_course.lqr_trees_energy.energy_reach`), by dynamic programs on grids of 100 to 1600
points a side, and which starts that rules out.
"""

from __future__ import annotations

from dataclasses import dataclass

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
from ._study import Budget, Check, size, study
from ._tasks import run_tasks, task

__all__ = ["PARAMS", "FORCE_LIMIT", "REGION", "BUILD", "blog_gain", "energy_policy", "grid", "basin_map",
           "controllers", "VARIANTS", "VARIANT", "MPC_WINDOW", "variant_params", "variant_controllers",
           "variant_grid", "variant_steps", "mpc_controller", "mpc_window", "VERIFY_STEPS", "energy_rungs"]


@dataclass(frozen=True, kw_only=True)
class LqrTreeBudget(Budget):
    """lqr_trees' size: the tree builder's options, and the grids and samples that measure the tree."""

    grid: int = size()
    """Points per side of the basin maps."""
    robust_grid: int = size()
    """Points per side of the robustness maps."""
    verify_samples: int = size()
    """Sampled starts inside the funnels whose convergence is checked."""
    reach_grid: int = size()
    """Points per side of the reach test's grid of starts."""
    reach_iterations: int = size()
    """Iterations of the reach test's trajectory optimisation."""
    build: dict = size("options")
    """Keyword arguments of ``build_tree`` (its rounds and samples)."""
    variant_grid: int = size()
    """Points per side of the variant's maps."""
    mpc: bool = size("flag")
    """Whether to map the MPC's basin on the same window (slow)."""


@dataclass(frozen=True, kw_only=True)
class EnergyReachBudget(Budget):
    """energy_reach's size: the basin grid, and the dynamic programs (grid size, steps, omega_max)."""

    grid: int = size()
    """Points per side of the basin grid whose starts are classified."""
    rungs: tuple = size("rows")
    """One dynamic program per row: (points per side, steps, largest |omega| in rad/s)."""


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
    """The actuator-limits chapter's MPC (:func:`cartpole_course.studies.limits.mpc_controller`)."""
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


# ------------------------------------------------- the study's tasks (each a function of its arguments)
#: The variant's maps: in the report's degree reading, and in radians.
VARIANT_READINGS = (("deg", ("lqr", "near", "wide", "near_discrete", "near_affine")), ("rad", ("lqr", "near")))


def _timed(fn, *args):
    """``fn(*args)`` and its wall seconds."""
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _timed_tree(build, seed):
    """The chapter's tree, and the wall and CPU seconds of its build."""
    t0, c0 = time.perf_counter(), time.process_time()
    tree = build_tree(PARAMS, FORCE_LIMIT, REGION, seed, **build)
    return tree, time.perf_counter() - t0, time.process_time() - c0


def _basin(tree, name, n, steps):
    factory, limit = controllers(tree)[name]
    return basin_map(factory, n, steps, force_limit=limit)


def _robust(tree, name, rn, fld=None, factor=None):
    """A robustness map of the tree's or the energy controller's policy; nominal when ``fld`` is None."""
    factory = (lambda: tree.policy) if name == "tree" else energy_policy
    if fld is None:
        return basin_map(factory, rn, 1500)
    return basin_map(factory, rn, 1500, params=PARAMS.replace(**{fld: getattr(PARAMS, fld) * factor}))


def _verify_funnels(tree, samples):
    """Sampled starts inside the funnels, and whether the tree's policy brings each to the goal."""
    rng = np.random.default_rng(12345)
    draws = rng.uniform(REGION[0], REGION[1], size=(20 * samples, 4))
    inside = draws[tree.contains(draws)][:samples]
    return inside, _converges(tree.policy, inside, VERIFY_STEPS)


def _reach(tree, reach_grid, iterations):
    th, om = grid(reach_grid)
    T, O = np.meshgrid(th, om, indexing="ij")
    starts = np.stack([0 * T, 0 * T, T, O], axis=-1).reshape(-1, 4)
    reach = reach_test(PARAMS, starts, 500, FORCE_LIMIT, tree.K[0], iterations=iterations)
    return reach, _converges(tree.policy, starts, 500), _converges(energy_policy(), starts, 500), starts


def _mpc_window(tree):
    wth, wom = mpc_window()
    ctl = mpc_controller()
    mpc_ok = basin_of_attraction(ctl, wth, wom, PARAMS, steps=500, force_limit=FORCE_LIMIT, vectorized=False).success
    tree_win = basin_of_attraction(tree.policy, wth, wom, PARAMS, steps=500, force_limit=FORCE_LIMIT).success
    return mpc_ok, tree_win, wth, wom, ctl.n_fallback


def _variant(controller, nv, reading):
    th_v, om_v = variant_grid(nv, reading)
    return variant_steps(*controller, th_v, om_v)


@study("lqr_trees", chapter="ch-lqr-trees", verify=_verify,
       book=LqrTreeBudget(seeds=1, grid=31, robust_grid=15, verify_samples=100, reach_grid=5, reach_iterations=20,
                          build={**BUILD, "max_rounds": 10, "final_rounds": 2}, variant_grid=21, mpc=False),
       full=LqrTreeBudget(seeds=1, grid=101, robust_grid=51, verify_samples=3000, reach_grid=15, reach_iterations=40,
                          build=BUILD, variant_grid=101, mpc=True))
def run(budget: LqrTreeBudget, out) -> dict:
    """The chapter's LQR-tree (|F| <= 1 N, blog's robot): build, basins, robustness, verification, reach."""
    n, seed = budget.grid, 0
    timings = {}
    tree, timings["build_wall"], timings["build_cpu"] = run_tasks(
        [task(_timed_tree, budget.build, seed)], "the build (one sequence of rounds)")[0]
    tree.save(out / "tree.npz")

    # everything else measures the built tree: independent tasks, all sent at once
    jobs = {f"basin {name} {steps}": task(_timed, _basin, tree, name, n, steps)
            for name in controllers(tree) for steps in (500, 1500)}
    rn = budget.robust_grid
    for label, fld, factor in VARIANTS:
        for name in ("tree", "energy"):
            jobs[f"robust {fld}_{factor}_{name}"] = task(_timed, _robust, tree, name, rn, fld, factor)
    for name in ("tree", "energy"):
        jobs[f"robust nominal_{name}"] = task(_timed, _robust, tree, name, rn)
    jobs["verify"] = task(_timed, _verify_funnels, tree, budget.verify_samples)
    jobs["reach"] = task(_timed, _reach, tree, budget.reach_grid, budget.reach_iterations)
    if budget.mpc:
        jobs["mpc_window"] = task(_timed, _mpc_window, tree)
    nv = budget.variant_grid
    ctls = variant_controllers()
    for reading, names in VARIANT_READINGS:
        for name in names:
            jobs[f"variant {reading} {name}"] = task(_timed, _variant, ctls[name], nv, reading)
    done = dict(zip(jobs, run_tasks(list(jobs.values()), "maps, checks and tests of the built tree")))
    seconds = {k: v[1] for k, v in done.items()}
    done = {k: v[0] for k, v in done.items()}

    maps = {"in_funnel": _in_funnel(tree, n)}
    for name in controllers(tree):
        for steps in (500, 1500):
            maps[f"{name}_{steps}"] = done[f"basin {name} {steps}"]
            timings[f"basin_{name}_{steps}"] = seconds[f"basin {name} {steps}"]
    np.savez_compressed(out / "basins.npz", **maps)

    robust = {k[len("robust "):]: v for k, v in done.items() if k.startswith("robust ")}
    np.savez_compressed(out / "robust.npz", **robust)

    inside, ok = done["verify"]
    np.savez_compressed(out / "verify.npz", states=inside, converged=ok)

    reach, tree_ok, energy_ok, starts = done["reach"]
    timings["reach"] = seconds["reach"]
    np.savez_compressed(out / "reach.npz", reached=reach.reached, error=reach.error, warm_start=reach.warm_start,
                        tree=tree_ok, energy=energy_ok, starts=starts)

    if budget.mpc:
        mpc_ok, tree_win, wth, wom, fallbacks = done["mpc_window"]
        timings["mpc_window"] = seconds["mpc_window"]
        np.savez_compressed(out / "mpc.npz", mpc=mpc_ok, tree=tree_win, theta=wth, theta_dot=wom,
                            fallbacks=np.array(fallbacks))

    variant = {}
    for reading, names in VARIANT_READINGS:
        for name in names:
            angle, full = done[f"variant {reading} {name}"]
            variant[f"{reading}_{name}_angle"] = angle.astype(np.int16)
            variant[f"{reading}_{name}_full"] = full.astype(np.int16)
    for name, (pts, gains) in ctls.items():
        variant[f"points_{name}"], variant[f"gains_{name}"] = pts, gains
    np.savez_compressed(out / "variant.npz", **variant)
    timings["variant"] = sum(v for k, v in seconds.items() if k.startswith("variant "))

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
              "force_limit": FORCE_LIMIT, "build": budget.build, "variants": [list(v) for v in VARIANTS],
              "verify_samples": budget.verify_samples, "reach_grid": budget.reach_grid,
              "variant_grid": nv, "variant": VARIANT, "mpc_window": MPC_WINDOW if budget.mpc else None}
    return {"config": config, "seeds": [seed], "metrics": metrics}


# ------------------------------------------------------------------ energy_reach
def energy_rungs(budget: "EnergyReachBudget") -> list:
    """The dynamic programs of the study: (grid size, steps, omega_max, key)."""
    return [(int(n), int(steps), float(om), f"{n}_{steps}_{om:g}") for n, steps, om in budget.rungs]


def _energy_run(n, steps, omega_max):
    from ..lqr_trees.energy import energy_reach

    return energy_reach(PARAMS, FORCE_LIMIT, steps, n_theta=n, n_theta_dot=n, omega_max=omega_max)


def _energy_rung(n, steps, omega_max, n_grid):
    """One rung of energy_reach (a task): the bounds on the basin grid, the starts out of reach, the hanging
    state's upper bound, and the seconds it took."""
    t0 = time.perf_counter()
    res = _energy_run(n, steps, omega_max)
    seconds = round(time.perf_counter() - t0, 1)
    upper, lower, out_ = _on_grid(res, n_grid)
    return upper, lower, out_, float(res.bounds(math.pi, 0.0)[0]), seconds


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
       book=EnergyReachBudget(seeds=1, grid=31, rungs=[[60, 50, 14.0], [100, 50, 14.0]]),
       full=EnergyReachBudget(seeds=1, grid=101, rungs=[[100, 450, 14.0], [200, 450, 14.0], [400, 450, 14.0],
                                                        [800, 450, 14.0], [1600, 450, 14.0], [400, 450, 18.0],
                                                        [400, 1450, 14.0]]))
def run_energy(budget: EnergyReachBudget, out) -> dict:
    """The pole's energy range reachable under |F| <= 1 N (blog's robot) within 9 s and 29 s, by dynamic
    programming on grids of several sizes, and on the basin grid which starts it rules out."""
    n_grid = budget.grid
    arrays, metrics = {}, {"out_of_reach": {}, "seconds": {}, "hanging_upper": {}}
    rungs = energy_rungs(budget)
    done = run_tasks([task(_energy_rung, n, steps, om, n_grid) for n, steps, om, _ in rungs],
                     "dynamic programs (one per rung)")
    for (_, _, _, key), (upper, lower, out_, hanging, seconds) in zip(rungs, done):
        metrics["seconds"][key] = seconds
        arrays[f"upper_{key}"], arrays[f"lower_{key}"], arrays[f"out_{key}"] = upper, lower, out_
        metrics["out_of_reach"][key] = float(out_.mean())
        metrics["hanging_upper"][key] = hanging
    np.savez_compressed(out / "energy.npz", **arrays)
    from ..lqr_trees.energy import tolerance_energies

    w_lo, w_hi = tolerance_energies(PARAMS)
    metrics["tolerance_energies"] = [w_lo, w_hi]
    config = {"grid": n_grid, "rungs": [list(r[:3]) for r in energy_rungs(budget)], "force_limit": FORCE_LIMIT,
              "params": "CartPoleParams.blog()", "tolerances": list(DEFAULT_TOL)}
    return {"config": config, "seeds": [], "metrics": metrics}
