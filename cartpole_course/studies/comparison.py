"""Part IV's studies: every contestant on the same plant, and a linear policy learned model-free.

``python -m cartpole_course.studies NAME --full`` stores each in ``results/NAME``:

``lqr_learning``
    Basic random search (Mania et al. 2018) and linear-Gaussian REINFORCE learn
    a = K s on the simulator's quadratic-cost problem, S seeds each; the
    certainty-equivalent design (Recht 2019) fits the model to N steps. Each
    gain is judged against the LQR gain K_inf by its distance and its exact
    cost on the linear model (:mod:`cartpole_course.control.quadratic_task`).
``comparison``
    Every contestant of the registry (:mod:`cartpole_course.compare.contestants`)
    that has landed, through the one harness (:func:`cartpole_course.compare.run`):
    balance from Gymnasium's starts and from wider ones, the basin grid,
    swing-up from hanging, the robustness sweeps, and the cost of a decision.
    It reads ``results/variance`` and ``results/lqr_learning``; run it after them,
    and again when a chapter with a new contestant lands.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..compare import (BALANCE_COLUMNS, CHANGES, SWINGUP_COLUMNS, Episodes, Plant, QuadraticTask, balance_trial,
                       build_contestants, decision_time, exact_cost, gain_distance, get_entry, grid_trial,
                       identify_and_design, lines_of_code, run, summarize, sweep, swingup_trial)
from . import _tasks
from ._study import Budget, Check, size, study

__all__ = ["ARRAY_TYPES", "LEARNING", "TRIALS", "episodes_from", "judge_gains", "key", "learning_configs",
           "make_trials"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class LqrLearningBudget(Budget):
    """lqr_learning's size: the common sizes, and the identification lengths."""

    identify_steps: tuple = size("ints")
    """Steps of data the identification uses, one design per length."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class ArenaTreeBudget(Budget):
    """lqr_tree_arena's size: the tree builder's options (its rounds)."""

    build: dict = size("options")
    """Keyword arguments of ``build_tree`` over the arena's defaults."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class ComparisonBudget(Budget):
    """The arena's size: episodes of each trial, the basin grid and the timing repeats."""

    wide_episodes: int = size()
    """Episodes of the wide balance trial."""
    grid: int = size()
    """Points per side of the basin grid."""
    swingup_episodes: int = size()
    """Episodes of the swing-up trial."""
    search_episodes: int = size()
    """Episodes the (slow) search controller plays of each trial."""
    robust_episodes: int = size()
    """Episodes of each robustness sweep."""
    timing_repeats: int = size()
    """Repeats of the decision-time measurement."""


# ------------------------------------------------------------ lqr_learning
#: The learners' settings (tuned once on seeds 100-103, then fixed; see the chapter).
LEARNING = {
    "random_search": dict(directions=8, step_size=1.0, noise=0.3),
    "linear_reinforce": dict(episodes=16, sigma=2.0, learning_rate=0.5),
}


def learning_configs(iterations: int, horizon: int = 500):
    """The two learners' configurations for ``iterations`` updates."""
    from ..rl.linear_reinforce import LinearReinforceConfig
    from ..rl.random_search import RandomSearchConfig

    return (RandomSearchConfig(iterations=iterations, horizon=horizon, **LEARNING["random_search"]),
            LinearReinforceConfig(iterations=iterations, horizon=horizon, **LEARNING["linear_reinforce"]))


def judge_gains(gains, task: QuadraticTask):
    """Relative cost gap (C(K) - C*) / C* and distance to K_inf of gains (..., 4) (the judge knows the model)."""
    Ts, Ta = task.linear_model()
    Q, sigma0 = task.q * np.eye(4), task.start_covariance
    K_inf = task.optimal_gain()
    c_star = exact_cost(K_inf, Ts, Ta, Q, task.r, sigma0)
    flat = np.asarray(gains, dtype=float).reshape(-1, 4)
    costs = np.array([exact_cost(k, Ts, Ta, Q, task.r, sigma0) if np.all(np.isfinite(k)) else np.inf
                      for k in flat])
    shape = np.shape(gains)[:-1]
    return (costs / c_star - 1.0).reshape(shape), gain_distance(gains, K_inf).reshape(shape)


def _first_below(gap, env_steps, level):
    """Per seed: environment steps when the gap first falls to ``level`` and stays below it (None: never)."""
    out = []
    for row in gap:
        above = np.flatnonzero(~(row <= level))
        k = 0 if not above.size else above[-1] + 1
        out.append(int(env_steps[k]) if k < row.size else None)
    return out


def _identify(task, steps_list, seeds):
    gains = np.full((len(steps_list), len(seeds), 4), np.nan)
    for i, n in enumerate(steps_list):
        for j, s in enumerate(seeds):
            gains[i, j] = identify_and_design(task, n, np.random.default_rng((s, 5)))[0]
    return gains


def _verify_learning(stored):
    from ..rl import linear_reinforce, random_search

    a = stored.arrays("lqr_learning")
    rs_cfg, lr_cfg = learning_configs(3)
    rs = random_search.train(rs_cfg, seeds=[0])
    lr = linear_reinforce.train(lr_cfg, seeds=[0])
    task = QuadraticTask()
    n = int(a["identify_steps"][0])
    ident = identify_and_design(task, n, np.random.default_rng((0, 5)))[0]
    why_learn = ("float64 gains after 3 steps of a gradient estimate from seeded rollouts of 200 steps; "
                 "rounding (~1e-15) grows with the rollouts' conditioning to ~1e-12; 1e-8 relative allows "
                 "that and catches any other change")
    return [Check.close("random search, seed 0, first 3 iterations", a["random_search_gains"][0, :4], rs.gains[0],
                        rtol=1e-8, atol=1e-12, why=why_learn),
            Check.close("linear REINFORCE, seed 0, first 3 iterations", a["linear_reinforce_gains"][0, :4],
                        lr.gains[0], rtol=1e-8, atol=1e-12, why=why_learn),
            Check.close(f"certainty equivalence, seed 0, {n} steps", a["identify_gains"][0, 0], ident,
                        rtol=1e-9, atol=1e-12,
                        why="least squares on the logged steps, then a Riccati solve (LAPACK): both well "
                            "conditioned here; measured 2.8e-13 relative under the foreign-CPU mode")]


@study("lqr_learning", book=LqrLearningBudget(seeds=2, episodes=20, identify_steps=[100, 1000]),
       full=LqrLearningBudget(seeds=10, episodes=600, identify_steps=[50, 100, 200, 500, 1000, 2000, 5000, 10000]),
       chapter="ch-comparison", verify=_verify_learning)
def run_lqr_learning(budget: LqrLearningBudget, out) -> dict:
    """Learn a = K s model-free (random search, linear REINFORCE) and from a fitted model; judge against K_inf."""
    from ..rl import linear_reinforce, random_search

    seeds = list(range(budget.seeds))
    task = QuadraticTask()
    rs_cfg, lr_cfg = learning_configs(budget.episodes)
    steps_list = list(budget.identify_steps)
    rs, lr, ident = _tasks.run_tasks([_tasks.task(random_search.train, rs_cfg, seeds=seeds),
                                      _tasks.task(linear_reinforce.train, lr_cfg, seeds=seeds),
                                      _tasks.task(_identify, task, steps_list, seeds)],
                                     "learners (all seeds each) and the identification")
    results = {"random_search": rs, "linear_reinforce": lr}
    arrays, metrics = {}, {}
    for name, res in results.items():
        gap, dist = judge_gains(res.gains, task)
        arrays.update({f"{name}_gains": res.gains, f"{name}_env_steps": res.env_steps,
                       f"{name}_final_gains": res.final_gains, f"{name}_gap": gap, f"{name}_distance": dist})
        metrics[name] = {"final_gap": gap[:, -1], "final_distance": dist[:, -1],
                         "median_final_gap": float(np.median(gap[:, -1])),
                         "median_final_distance": float(np.median(dist[:, -1])),
                         "steps_to_gap_10pct": _first_below(gap, res.env_steps, 0.10),
                         "steps_to_gap_1pct": _first_below(gap, res.env_steps, 0.01),
                         "env_steps": int(res.env_steps[-1]), "train_seconds_per_seed": res.seconds / len(seeds)}
    gap, dist = judge_gains(ident, task)
    arrays.update({"identify_steps": np.array(steps_list), "identify_gains": ident, "identify_gap": gap,
                   "identify_distance": dist})
    metrics["identify"] = {"median_gap": np.median(gap, axis=1), "median_distance": np.median(dist, axis=1)}
    np.savez_compressed(out / "lqr_learning.npz", **arrays)
    K_inf = task.optimal_gain()
    Ts, Ta = task.linear_model()
    metrics["K_inf"] = K_inf
    metrics["C_star"] = exact_cost(K_inf, Ts, Ta, task.q * np.eye(4), task.r, task.start_covariance)
    config = {"task": {"q": task.q, "r": task.r, "horizon": task.horizon, "reset_bounds": task.reset_bounds,
                       "fail_cost": task.fail_cost},
              "random_search": rs_cfg, "linear_reinforce": lr_cfg, "identify_steps": steps_list}
    return {"config": config, "seeds": seeds, "metrics": metrics}


# ----------------------------------------------------------- lqr_tree_arena
#: build_tree's options for Part IV's tree: the LQR-trees chapter's rounds and stopping rule as they were when
#: this tree was stored (it meets the rule in 34 rounds), without the final falsification passes that chapter's
#: own tree has since been given (``studies.lqr_trees.BUILD``).
ARENA_BUILD = {"max_rounds": 80, "max_branches": 200, "batch_size": 100, "n_consecutive": 100}
def _arena_tree_args(budget: Budget) -> tuple:
    """build_tree's arguments for the arena's plant: Gymnasium's robot, its actuator, the LQR-trees chapter's
    sampling region and options."""
    from .lqr_trees import REGION

    plant = Plant()
    return (plant.params, plant.force_limit, REGION, 0), {**ARENA_BUILD, **budget.build}


def _verify_arena_tree(stored):
    from ..lqr_trees import LQRTree, build_tree

    args, options = _arena_tree_args(stored.budget)
    tree = LQRTree.load(stored.file("tree.npz"))
    from .lqr_trees import tree_prefix_checks

    again = build_tree(*args, **{**options, "max_rounds": 2})
    return tree_prefix_checks(tree, again)


def _timed_build(args, options):
    """The arena's tree and the CPU seconds its build took (one task: the rounds build on each other)."""
    from ..lqr_trees import build_tree

    start = time.process_time()
    tree = build_tree(*args, **options)
    return tree, time.process_time() - start


@study("lqr_tree_arena", book=ArenaTreeBudget(seeds=1, build={"max_rounds": 3}),
       full=ArenaTreeBudget(seeds=1, build={}), chapter="ch-comparison", verify=_verify_arena_tree)
def run_arena_tree(budget: ArenaTreeBudget, out) -> dict:
    """The LQR-tree of Part IV: the LQR-trees chapter's build, for the arena's plant (Gymnasium's robot, 10 N)."""
    args, options = _arena_tree_args(budget)
    tree, cpu = _tasks.run_tasks([_tasks.task(_timed_build, args, options)], "the build (one sequence of rounds)")[0]
    tree.save(out / "tree.npz")
    info = tree.info
    metrics = {"branches": tree.n_branches, "nodes": tree.n_nodes, "entry_nodes": int(tree.entry.sum()),
               "rho_goal": info["rho_goal"], "rounds": info["rounds"], "samples": info["samples"],
               "converged": info["converged"], "best_consecutive": info["best_consecutive"],
               "build_cpu_seconds": round(cpu, 1)}
    config = {"params": dataclasses.asdict(args[0]),
              "force_limit": args[1], "region": [list(r) for r in args[2]], "seed": args[3], "build": options}
    return {"config": config, "seeds": [args[3]], "metrics": metrics}


# --------------------------------------------------------------- comparison
#: How each array of :class:`~cartpole_course.compare.Episodes` is stored.
ARRAY_TYPES = {"lengths": np.int16, "failed": np.bool_, "success": np.bool_, "settle_step": np.int16,
               "upright_step": np.int16, "peak_force": np.float32, "rms_force": np.float32,
               "centre_fraction": np.float32}
TRIALS = ("balance", "wide", "basin", "swingup")
#: Balance episodes the verify replays for every contestant but the search (keeps it within seconds).
VERIFY_EPISODES = 3


def key(name: str) -> str:
    """A contestant's name as a file key."""
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


def make_trials(budget: Budget) -> dict:
    """The trials of the study at this budget."""
    n = budget.test_episodes
    g = budget.grid
    return {"balance": balance_trial(n),
            "wide": balance_trial(budget.wide_episodes, bounds=(-0.2, 0.2), name="wide"),
            "basin": grid_trial(np.linspace(-np.pi, np.pi, g), np.linspace(-8.0, 8.0, g)),
            "swingup": swingup_trial(budget.swingup_episodes)}


def _store(ep: Episodes) -> dict:
    return {k: np.asarray(v).astype(ARRAY_TYPES[k]) for k, v in ep.arrays().items()}


def episodes_from(arrays: dict, name: str, trial: str) -> Episodes:
    """A stored contestant's :class:`~cartpole_course.compare.Episodes` of one trial."""
    k = key(name)
    return Episodes(trial, *(arrays[f"{k}__{a}"].astype(np.float64 if ARRAY_TYPES[a] == np.float32 else
                                                        (np.int64 if ARRAY_TYPES[a] == np.int16 else bool))
                             for a in Episodes.ARRAYS))


def _subset_for(contestant, budget):
    """Episodes a slow contestant plays (the first few of each trial); None: all."""
    return budget.search_episodes if contestant.name == "search" else None


def _verify_arena(stored):
    names = [r["name"] for r in stored.summary["config"]["contestants"]]
    quick = [n for n in names if n != "search"]
    contestants, _ = build_contestants(names=quick)
    a = stored.arrays("balance")
    trial = balance_trial(VERIFY_EPISODES).subset(slice(0, VERIFY_EPISODES))
    checks = []
    for c in contestants:
        again = _store(run(c, trial))
        for arr in ("lengths", "success"):
            checks.append(Check(f"{c.name}: first {VERIFY_EPISODES} balance episodes, {arr}",
                                a[f"{key(c.name)}__{arr}"][:, :VERIFY_EPISODES], again[arr],
                                why="episode lengths and success of fixed controllers from seeded starts: a "
                                    "length changes only if a state comes within rounding of the track's or "
                                    "the angle's limit, or a greedy action's two values within rounding"))
        checks.append(Check.close(f"{c.name}: first {VERIFY_EPISODES} balance episodes, peak_force",
                                  a[f"{key(c.name)}__peak_force"][:, :VERIFY_EPISODES], again["peak_force"],
                                  rtol=1e-5, atol=1e-6,
                                  why="the largest |F| of each episode: float64 feedback (or float32 networks, "
                                      "~1e-7), and OSQP's MPC solution to its tolerance"))
    return checks


#: Contestants whose jobs take longest (they go first, so that the two workers finish together).
_SLOW_FIRST = ("MPC", "search", "LQR-tree", "energy shaping")
#: Entries rebuilt for every changed plant in the robustness sweeps (the rows "NAME, redesigned").
REDESIGNED = ("clamped LQR", "MPC")


def _play(name: str, budget: Budget) -> dict:
    """One contestant through every trial, the robustness sweeps and the decision timing: one worker's job.

    It builds the contestant itself (from its registry entry), so nothing but arrays and numbers crosses
    between processes; every episode's randomness comes from its trial, so a job's result does not depend on
    the process or on the other jobs.
    """
    start = time.perf_counter()
    plant = Plant()
    build_contestants(plant, names=[name])  # once to warm up: the row's design time is not the process's imports
    built, missing = build_contestants(plant, names=[name])
    if not built:
        return {"name": name, "missing": missing[0]}
    c = built[0]
    trials = make_trials(budget)
    dt = plant.params.dt
    n = _subset_for(c, budget)
    out = {"name": name, "arrays": {}, "metrics": {}, "robustness": {}}
    for tname, trial in trials.items():
        if n is not None and tname == "basin":
            continue  # a map of the search would take hours
        cols = SWINGUP_COLUMNS if tname == "swingup" else BALANCE_COLUMNS
        ep = run(c, trial if n is None else trial.subset(slice(0, n)), plant)
        out["arrays"][tname] = {f"{key(c.name)}__{k}": v for k, v in _store(ep).items()}
        entry = {k: e.as_list() for k, e in summarize(ep, dt, cols).items()}
        entry["episodes"] = int(ep.lengths.shape[1])
        out["metrics"][tname] = entry
    if c.name != "search":
        robust = trials["balance"].subset(slice(0, budget.robust_episodes))
        for change in CHANGES:
            out["robustness"][change.name] = sweep([c], robust, change, plant)
    out["row"] = {"name": c.name, "family": c.family, "chapter": c.chapter, "members": c.members,
                  "source": c.source, "lines_of_code": lines_of_code(c.source), "note": c.note,
                  "ideal_actuator": c.ideal_actuator, "needs": c.needs}
    out["decision_us"] = decision_time(c, repeats=1 if c.name == "search" else budget.timing_repeats)
    out["seconds"] = round(time.perf_counter() - start, 1)
    return out


def _redesign(name: str, budget: Budget) -> dict:
    """The robustness rows of entry ``name`` rebuilt for every changed plant: one worker's job."""
    plant = Plant()
    robust = make_trials(budget)["balance"].subset(slice(0, budget.robust_episodes))
    return {change.name: sweep([], robust, change, plant, redesigned=[get_entry(name)]) for change in CHANGES}


@study("comparison",
       book=ComparisonBudget(seeds=1, test_episodes=40, wide_episodes=20, grid=7, swingup_episodes=4,
                             search_episodes=1, robust_episodes=10, timing_repeats=5),
       full=ComparisonBudget(seeds=1, test_episodes=1000, wide_episodes=300, grid=31, swingup_episodes=20,
                             search_episodes=5, robust_episodes=100, timing_repeats=20),
       chapter="ch-comparison", verify=_verify_arena,
       reads=("variance", "lqr_learning", "ac_blog", "pg_cartpole", "sarsa_cartpole_optimistic", "lqr_tree_arena"))
def run_comparison(budget: ComparisonBudget, out) -> dict:
    """Every landed contestant on the same plant: balance, wide starts, basin grid, swing-up, robustness, cost.

    Each contestant (and each redesigned entry of the robustness sweeps) is one task (:func:`run_tasks`).
    """
    from ..compare import ENTRIES

    plant = Plant()
    trials = make_trials(budget)
    names = [e.name for e in ENTRIES]
    order = sorted(names, key=lambda nm: (nm not in _SLOW_FIRST, _SLOW_FIRST.index(nm) if nm in _SLOW_FIRST else 0))
    done = _tasks.run_tasks([_tasks.task(_play, nm, budget) for nm in order]
                            + [_tasks.task(_redesign, nm, budget) for nm in REDESIGNED],
                            "contestants and redesigned entries")
    played = {d["name"]: d for d in done[:len(order)]}
    redesigned = dict(zip(REDESIGNED, done[len(order):]))
    ran = [played[nm] for nm in names if "missing" not in played[nm]]
    missing = [played[nm]["missing"] for nm in names if "missing" in played[nm]]
    metrics = {t: {} for t in TRIALS}
    for tname in TRIALS:
        arrays = {}
        for d in ran:
            if tname in d["arrays"]:
                arrays.update(d["arrays"][tname])
                metrics[tname][d["name"]] = d["metrics"][tname]
        np.savez_compressed(out / f"{tname}.npz", **arrays)
    rob_arrays, rob_metrics = {}, {}
    for change in CHANGES:
        res = {}
        for d in ran:
            res.update(d["robustness"].get(change.name, {}))
        for nm in REDESIGNED:
            res.update(redesigned[nm][change.name])
        rob_metrics[change.name] = {row: s.mean(axis=(1, 2)) for row, s in res.items()}
        rob_arrays.update({f"{key(change.name)}__{key(row)}": s.sum(axis=1).astype(np.uint8) for row, s in res.items()})
    np.savez_compressed(out / "robustness.npz", **rob_arrays)
    rows = [d["row"] for d in ran]
    config = {"plant": plant.describe(), "contestants": rows,
              "missing": [{"name": m.name, "family": m.family, "chapter": m.chapter, "reason": m.reason}
                          for m in missing],
              "trials": {t: {"episodes": tr.n_episodes, "steps": tr.steps, "rule": tr.rule, "seed": tr.seed,
                             "x_limit": tr.x_limit, "theta_limit": tr.theta_limit} for t, tr in trials.items()},
              "changes": [{"name": c.name, "field": c.field, "levels": list(c.levels), "unit": c.unit}
                          for c in CHANGES],
              "robust_episodes": budget.robust_episodes, "search_episodes": budget.search_episodes,
              "redesigned": list(REDESIGNED), "grid": budget.grid}
    metrics["robustness"] = rob_metrics
    metrics["decision_us"] = {d["name"]: d["decision_us"] for d in ran}
    metrics["job_seconds"] = {d["name"]: d["seconds"] for d in ran}  # wall time of each contestant's job
    return {"config": config, "seeds": [trials["balance"].seed], "metrics": metrics}
