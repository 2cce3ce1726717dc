r"""The registry of contestants: each entry builds itself from the package and ``results/``.

Every controller and learned policy of the course is an :class:`Entry`: a name,
its family, its chapter, its algorithm file and a ``build(plant, results)``
function that returns a :class:`~cartpole_course.compare.protocol.Contestant`.
Model-based entries design themselves for the plant they are given, with their
own chapter's functions (``redesign=True``: the robustness tests can rebuild
them for a changed model). Learned entries load the stored policies of their
chapter's full-size study; nothing is trained here.

An entry whose chapter has not landed yet (its module, or its stored results,
is missing) raises :class:`~cartpole_course.compare.protocol.NotLanded`;
:func:`build_contestants` turns that into a :class:`Missing` row with the
reason, so the leader table shows the row as "not landed yet" instead of
failing, and the row appears by itself once the chapter lands.

The LQR design of Part IV is one for all model-based rows: report ``002``'s
weights :math:`Q = 5I`, :math:`R = 1` per step of the 50 Hz Euler model,
:math:`K_\infty` = :func:`cartpole_course.lqr.dlqr_gain`.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..params import CartPoleParams
from .arena import Plant
from .protocol import ActionPolicy, Contestant, ForcePolicy, GainsPolicy, Needs, NotLanded

__all__ = ["ENTRIES", "Entry", "Missing", "Q_LQR", "REINFORCE_MEMBERS", "R_LQR", "SARSA_STUDY", "SearchPolicy",
           "TREE_STUDIES", "build_contestants", "get_entry", "lqr_design"]

#: Report 002's state weight, per step of the 50 Hz model.
Q_LQR = 5.0 * np.eye(4)
#: Report 002's force weight (ρ = 1), per step.
R_LQR = 1.0
#: The RL chapter's REINFORCE plays its first this-many stored seeds (of 30): the arena's cost grows with members.
REINFORCE_MEMBERS = 10


def lqr_design(params: CartPoleParams) -> np.ndarray:
    r""":math:`K_\infty`, shape (4,): the discrete LQR gain of Part IV for ``params`` (a = K s).

    ``dlqr_gain(Ts, Ta, 5 I, 1)`` on the Euler model about the upright
    (:func:`cartpole_course.lqr.upright_discrete_system`).
    """
    from ..control import lqr

    Ts, Ta = lqr.upright_discrete_system(params)
    return lqr.dlqr_gain(Ts, Ta, Q_LQR, R_LQR)[0]


@dataclass(frozen=True)
class Entry:
    """A registered contestant.

    Attributes
    ----------
    name, family, chapter : str
    source : str
        Its algorithm file, relative to the package (for the lines-of-code column).
    build : callable
        ``build(plant, results) -> Contestant``; ``results`` is the results folder.
    redesign : bool
        It is designed from the model: the robustness tests may rebuild it for the changed plant.
    description : str
    """

    name: str
    family: str
    chapter: str
    source: str
    build: object
    redesign: bool = False
    description: str = ""


@dataclass(frozen=True)
class Missing:
    """A contestant that could not be built here, and why."""

    name: str
    family: str
    chapter: str
    reason: str


# ------------------------------------------------------------ helpers
def _module(name: str):
    try:
        return importlib.import_module(f"cartpole_course.{name}")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("cartpole_course"):
            raise NotLanded(f"module cartpole_course.{name} is not in the package yet") from None
        raise


def _stored(name: str, results):
    from .._results import load_results

    try:
        return load_results(name, results)
    except FileNotFoundError:
        where = Path(results) / name if results is not None else f"results/{name}"
        raise NotLanded(f"no stored results in {where}/ (`python -m cartpole_course.studies {name} --full`)") \
            from None


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


# ---------------------------------------------------- model-based rows
def _lqr(plant, results, ideal=True):
    K, seconds = _timed(lambda: lqr_design(plant.params))
    from ..system.simulate import linear_policy

    name = "LQR" if ideal else "clamped LQR"
    note = ("as designed: the actuator's limit does not apply (a reference row)" if ideal
            else "the same gain, force clipped to the actuator's limit")
    return Contestant(name, "model-based", ForcePolicy(linear_policy(K)), Needs(True, True, design_seconds=seconds),
                      "control/lqr.py", "ch-lqr", note, ideal_actuator=ideal, extra={"K": K})


def _mpc(plant, results, horizon=50):
    from ..control import lqr
    from ..control.mpc import MPCController

    if plant.force_limit is None:
        raise ValueError("MPC needs a plant with a force limit")

    def make():
        Ts, Ta = lqr.upright_discrete_system(plant.params)
        return MPCController(Ts, Ta, -Q_LQR, -R_LQR, horizon, plant.force_limit, terminal_reward="lqr",
                             backend="osqp", warm_start=False, on_infeasible="clip")

    controller, seconds = _timed(make)
    return Contestant("MPC", "model-based", ForcePolicy(controller, per_state=True),
                      Needs(True, True, design_seconds=seconds), "control/mpc.py", "ch-limits",
                      f"N = {horizon}, terminal reward = the LQR value, |F| <= {plant.force_limit:g} N",
                      extra={"controller": controller})


def _energy(plant, results):
    from ..control.energy import energy_shaping_policy

    limit = plant.force_limit if plant.force_limit is not None else 10.0
    policy, seconds = _timed(lambda: energy_shaping_policy(plant.params, lqr_gain=lqr_design(plant.params),
                                                           force_limit=limit))
    return Contestant("energy shaping", "model-based", ForcePolicy(policy), Needs(True, True, design_seconds=seconds),
                      "control/energy.py", "ch-swingup", "the chapter's gains; K_inf near the top")


class SearchPolicy:
    """The swing-up chapter's receding-horizon search as a stateful batch policy.

    Every ``MACRO_STEPS`` steps it runs :func:`cartpole_course.search.forward_search`
    from each running episode's state and then applies the best first macro
    (:class:`cartpole_course.search.MacroPolicy`), as
    :func:`cartpole_course.search.swing_up` does for one state.

    Parameters
    ----------
    params : CartPoleParams
    gains : ndarray, shape (12, 5)
        :func:`cartpole_course.search.reference_gains` for ``params``.
    depth : int
    force_limit, x_max : float
        The actuator (N) and the track half-length (m) the search plans with.
    """

    def __init__(self, params, gains, depth=4, force_limit=10.0, x_max=2.4):
        from .._validate import as_matrix, check_params, integer, positive_real
        from ..control.search import reference_states

        refs = reference_states()
        check_params(params)
        gains = as_matrix(gains, (len(refs), 5), "gains")
        self.depth = integer(depth, "depth", 1)
        self.force_limit, self.x_max = positive_real(force_limit, "force_limit"), positive_real(x_max, "x_max")
        self.params, self.gains, self.refs = params, gains, refs
        self.decision_seconds = []
        self.reset(1)

    def reset(self, n_episodes: int) -> None:
        self._t, self._index = 0, np.zeros(n_episodes, dtype=np.int64)

    def __call__(self, states, active):
        from ..control.search import MACRO_STEPS, MacroPolicy, forward_search

        if self._t % MACRO_STEPS == 0:
            for i in np.flatnonzero(active):
                d = forward_search(states[i], self.params, self.gains, self.refs, self.depth, self.force_limit,
                                   self.x_max)
                self._index[i] = d.best_index
                self.decision_seconds.append(d.elapsed)
        self._t += 1
        return MacroPolicy(self.gains, self.refs, self._index)(np.array(states, dtype=np.float64))


def _search(plant, results, depth=4):
    from ..control.search import reference_gains

    limit = plant.force_limit if plant.force_limit is not None else 10.0
    gains, seconds = _timed(lambda: reference_gains(plant.params))
    policy = SearchPolicy(plant.params, gains, depth, limit, plant.params.x_threshold)
    return Contestant("search", "model-based", ForcePolicy(policy, stateful=True),
                      Needs(True, True, design_seconds=seconds, note="simulates the model at every decision"),
                      "control/search.py", "ch-swingup", f"12 affine-LQR macros of 1 s, depth {depth}, |F| <= {limit:g} N")


class _TreeRun:
    """A stored LQR-tree's policy in the harness's stateful protocol (fresh memory at each ``reset``)."""

    def __init__(self, tree):
        from ..lqr_trees import LQRTree

        if not isinstance(tree, LQRTree):
            raise TypeError(f"tree must be an LQRTree, got {type(tree).__name__}")
        self.tree, self.policy = tree, tree.policy

    def reset(self, n_episodes: int) -> None:
        self.policy.reset()

    def __call__(self, states, active):
        return self.policy(states)


#: Where the LQR-tree row's tree comes from, in order of preference: Part IV's tree, built for the arena's plant
#: (``lqr_tree_arena``), then the LQR-trees chapter's own (built for the blog's robot and 1 N).
TREE_STUDIES = ("lqr_tree_arena", "lqr_trees")


def _lqr_tree(plant, results):
    mod = _module("lqr_trees")
    root = Path(results if results is not None else _results_root())
    paths = [root / name / "tree.npz" for name in TREE_STUDIES]
    trees = [(p, mod.LQRTree.load(p)) for p in paths if p.exists()]
    if not trees:
        raise NotLanded(f"no stored tree at {' or '.join(str(p) for p in paths)} (the LQR-trees chapter's study, "
                        "or Part IV's lqr_tree_arena)")
    path, tree = next(((p, t) for p, t in trees if t.params == plant.params), trees[0])
    note = (f"stored tree of {tree.n_nodes} nodes ({path.parent.name}), its forces clipped to "
            f"{tree.force_limit:g} N by the tree")
    if tree.params != plant.params:
        note += (f"; built for another robot (pole length {tree.params.length:g} m) than this plant's "
                 f"({plant.params.length:g} m); not rebuilt here")
    return Contestant("LQR-tree", "model-based", ForcePolicy(_TreeRun(tree), stateful=True),
                      Needs(True, True, design_seconds=float(tree.info.get("build_seconds", float("nan"))),
                            note="built from the model (TVLQR funnels, simulations of the model)"),
                      "lqr_trees/build.py", "ch-lqr-trees", note, extra={"tree": tree})


def _results_root():
    from .._results import results_root

    return results_root()


def _rounded_lqr(plant, results, forces=(-10.0, 0.0, 10.0), name="LQR on 3 forces"):
    from ..system.simulate import linear_policy

    K = lqr_design(plant.params)
    lqr = linear_policy(K)
    table = np.asarray(forces, dtype=np.float64)

    def policy(states):
        a = lqr(states)
        return table[np.argmin(np.abs(a[..., None] - table), axis=-1)]

    label = "{" + ", ".join(f"{f:g}" for f in table) + "} N"
    return Contestant(name, "analysis", ForcePolicy(policy), Needs(True, True), "control/lqr.py",
                      "ch-comparison", f"K_inf s rounded to the nearest of {label} (a control experiment)")


# ------------------------------------------------------------- learned rows
def _reinforce(plant, results, greedy=False):
    from ..rl import ReinforceConfig, load_policies

    stored = _stored("variance", results)
    limit = max(stored.summary["config"]["limits"])
    episodes = stored.summary["budget"]["episodes"]
    task = ReinforceConfig(episodes=episodes, max_episode_steps=limit, progress=False).task  # the study's task
    policies = load_policies(stored.file("policies.npz"), f"limit_{limit}", obs_dim=task.obs_dim,
                             n_actions=task.n_actions)
    stored_seeds = len(policies)
    policies = policies[:REINFORCE_MEMBERS]
    lengths = stored.arrays("variance")[f"episode_lengths_{limit}"].astype(np.int64)
    runs = len(stored.summary["seeds"]) * len(stored.summary["config"]["limits"])
    needs = Needs(False, False, env_steps=float(lengths.sum(axis=1).mean()),
                  train_seconds=stored.summary["wall_seconds"] / runs,
                  note=f"{len(policies)} seeds x {episodes} episodes of <= {limit} steps; seconds: the study's "
                       f"wall time over its {runs} runs")
    name = "REINFORCE, greedy" if greedy else "REINFORCE"
    return Contestant(name, "learned", ActionPolicy(policies, task, greedy=greedy), needs, "rl/reinforce.py",
                      "ch-rl", f"the first {len(policies)} of {stored_seeds} trained seeds (members), "
                      f"{'greedy' if greedy else 'sampled'} actions")


def _random(plant, results):
    from ..rl import RandomPolicy
    from ..system.task import CartPoleTask

    task = CartPoleTask()
    return Contestant("random", "floor", ActionPolicy(RandomPolicy(task.n_actions), task), Needs(False, False),
                      "rl/random_policy.py", "ch-rl", "uniform over the two actions (the floor)")


def _linear_learned(plant, results, method):
    stored = _stored("lqr_learning", results)
    a = stored.arrays("lqr_learning")
    gains = a[f"{method}_final_gains"]
    steps = float(a[f"{method}_env_steps"][-1])
    secs = stored.summary["metrics"][method]["train_seconds_per_seed"]
    label = {"random_search": "linear, random search", "linear_reinforce": "linear, REINFORCE"}[method]
    source = {"random_search": "rl/random_search.py", "linear_reinforce": "rl/linear_reinforce.py"}[method]
    return Contestant(label, "learned", GainsPolicy(gains),
                      Needs(False, False, env_steps=steps, train_seconds=secs,
                            note=f"{gains.shape[0]} seeds; a = K s learned model-free"),
                      source, "ch-comparison", f"{gains.shape[0]} learned gains (members)")


def _actor_critic_blog(plant, results, run="stabilised"):
    ac = _module("rl.actor_critic")
    from ..rl import load_policies

    stored = _stored("ac_blog", results)
    cfg = stored.summary["config"]["configs"][run]
    task = ac.blog_task(force=cfg["force"], cos_sin=cfg.get("cos_sin", True))
    policies = load_policies(stored.file("networks.npz"), f"{cfg['key']}_policy", obs_dim=task.obs_dim,
                             n_actions=task.n_actions)
    seeds = stored.summary["seeds"]
    # A seed whose training diverged has non-finite weights: its network gives no action to play. The row
    # plays the other seeds and says which were left out (which flatters the run: the diverged seeds would
    # score nothing); with no finite seed there is no row.
    bad = [i for i, p in enumerate(policies)
           if not all(bool(np.all(np.isfinite(t.detach().numpy()))) for t in p.state_dict().values())]
    if len(bad) == len(policies):
        raise ValueError(f"the stored {run} policies of every seed ({len(bad)}) have non-finite weights (each "
                         "run diverged in training); there is nothing to play")
    kept = [p for i, p in enumerate(policies) if i not in bad]
    m = stored.summary["metrics"][run]
    steps = m.get("env_steps_per_seed")
    seconds = m.get("train_seconds")
    name = "actor-critic (blog)" if run == "stabilised" else f"actor-critic (blog, {run})"
    left_out = (f"; seeds {', '.join(str(seeds[i]) for i in bad)} diverged in training (non-finite weights) "
                "and are left out" if bad else "")
    return Contestant(name, "learned", ActionPolicy(kept, task),
                      Needs(False, False, env_steps=float(np.mean(steps)) if steps else None,
                            train_seconds=seconds / len(policies) if seconds else None,
                            note="trained on the blog's robot (pole 1 m, three forces, no angle limit)"),
                      "rl/actor_critic.py", "ch-actor-critic", f"{len(kept)} of {len(policies)} trained seeds, "
                      f"{run} run; never trained on this plant's robot{left_out}")


def _pg_cartpole(plant, results, config, label):
    _module("rl.one_step_ac")
    from ..rl import load_policies
    from ..system.task import CartPoleTask

    stored = _stored("pg_cartpole", results)
    cfg = stored.summary["config"]["configs"][config]
    m = stored.summary["metrics"][config]
    task = CartPoleTask()
    policies = load_policies(stored.file("networks.npz"), f"{cfg['key']}_policy", obs_dim=task.obs_dim,
                             n_actions=task.n_actions)
    episodes = stored.summary["budget"]["episodes"]
    source = {"ac": "rl/one_step_ac.py", "rb": "rl/reinforce_baseline.py"}[cfg["agent"]]
    return Contestant(label, "learned", ActionPolicy(policies, task),
                      Needs(False, False, env_steps=float(m["env_steps"]) / len(policies),
                            train_seconds=float(m["train_seconds"]) / len(policies),
                            note=f"report 004's settings, {episodes} training episodes per seed (the stored size)"),
                      source, "ch-actor-critic", f"{len(policies)} trained seeds, {episodes} episodes each")


#: The value-based chapter's study whose CartPole policies play for n-step SARSA: its best CartPole recipe
#: (optimistic initial values: 10 of 10 seeds reach 475).
SARSA_STUDY = "sarsa_cartpole_optimistic"


def _sarsa(plant, results):
    sarsa = _module("rl.sarsa")
    from ..system.task import CartPoleTask

    stored = _stored(SARSA_STUDY, results)
    path = stored.file("cartpole_policies.npz")
    if not path.exists():
        raise NotLanded(f"results/{SARSA_STUDY} stores no weights (cartpole_policies.npz); recompute it with "
                        f"`python -m cartpole_course.studies {SARSA_STUDY} --full`")
    policies = sarsa.load_sarsa_policies(path)
    returns = stored.arrays("cartpole")["returns"].astype(np.float64)  # CartPole: one point per step
    m = stored.summary["metrics"]
    cfg = stored.summary["config"]["solve"]
    return Contestant("n-step SARSA", "learned", ActionPolicy(policies, CartPoleTask(), greedy=True),
                      Needs(False, False, env_steps=float(returns.sum(axis=1).mean()),
                            train_seconds=float(m["seconds"]["training"]) / len(policies),
                            note=f"{len(policies)} seeds x {cfg['episodes']} episodes; seconds: the batch's training "
                                 "time over its seeds"),
                      "rl/sarsa.py", "ch-value-based",
                      f"the final weights of {len(policies)} trained seeds ({SARSA_STUDY}: n = {cfg['n']}, "
                      f"epsilon = {cfg['epsilon']:g}), greedy")


def _entry(name, family, chapter, source, build, redesign=False, description=""):
    return Entry(name, family, chapter, source, build, redesign, description)


#: Every contestant of Part IV, in the leader table's order.
ENTRIES = (
    _entry("LQR", "model-based", "ch-lqr", "control/lqr.py", _lqr, True, "K_inf, no force limit"),
    _entry("clamped LQR", "model-based", "ch-limits", "control/lqr.py", lambda p, r: _lqr(p, r, ideal=False), True,
           "K_inf clipped to the actuator"),
    _entry("MPC", "model-based", "ch-limits", "control/mpc.py", _mpc, True, "constrained QP every step"),
    _entry("energy shaping", "model-based", "ch-swingup", "control/energy.py", _energy, True, "swing-up, then K_inf"),
    _entry("search", "model-based", "ch-swingup", "control/search.py", _search, True, "receding-horizon macro search"),
    _entry("LQR-tree", "model-based", "ch-lqr-trees", "lqr_trees/build.py", _lqr_tree, False, "stored tree"),
    _entry("REINFORCE", "learned", "ch-rl", "rl/reinforce.py", _reinforce),
    _entry("REINFORCE, greedy", "learned", "ch-rl", "rl/reinforce.py", lambda p, r: _reinforce(p, r, greedy=True)),
    _entry("REINFORCE with baseline", "learned", "ch-actor-critic", "rl/reinforce_baseline.py",
           lambda p, r: _pg_cartpole(p, r, "REINFORCE with baseline", "REINFORCE with baseline")),
    _entry("one-step actor-critic", "learned", "ch-actor-critic", "rl/one_step_ac.py",
           lambda p, r: _pg_cartpole(p, r, "actor-critic", "one-step actor-critic")),
    _entry("actor-critic (blog)", "learned", "ch-actor-critic", "rl/actor_critic.py", _actor_critic_blog),
    _entry("actor-critic (blog, vanilla)", "learned", "ch-actor-critic", "rl/actor_critic.py",
           lambda p, r: _actor_critic_blog(p, r, "vanilla")),
    _entry("actor-critic (blog, vanilla_adam)", "learned", "ch-actor-critic", "rl/actor_critic.py",
           lambda p, r: _actor_critic_blog(p, r, "vanilla_adam")),
    _entry("n-step SARSA", "learned", "ch-value-based", "rl/sarsa.py", _sarsa),
    _entry("linear, random search", "learned", "ch-comparison", "rl/random_search.py",
           lambda p, r: _linear_learned(p, r, "random_search")),
    _entry("linear, REINFORCE", "learned", "ch-comparison", "rl/linear_reinforce.py",
           lambda p, r: _linear_learned(p, r, "linear_reinforce")),
    _entry("LQR on 3 forces", "analysis", "ch-comparison", "control/lqr.py", _rounded_lqr, True,
           "K_inf s rounded to -10, 0 or +10 N"),
    _entry("LQR on 2 forces", "analysis", "ch-comparison", "control/lqr.py",
           lambda p, r: _rounded_lqr(p, r, (-10.0, 10.0), "LQR on 2 forces"), True, "K_inf s rounded to -10 or +10 N"),
    _entry("random", "floor", "ch-rl", "rl/random_policy.py", _random),
)


def get_entry(name: str) -> Entry:
    for e in ENTRIES:
        if e.name == name:
            return e
    raise ValueError(f"unknown contestant {name!r}; known: {[e.name for e in ENTRIES]}")


def build_contestants(plant: Plant | None = None, names=None, results=None):
    """Build the registered contestants for ``plant``: ``(contestants, missing)``.

    Parameters
    ----------
    plant : Plant, optional
        The plant the model-based entries design themselves for (default :class:`Plant`).
    names : sequence of str, optional
        Only these entries (default all), in the registry's order.
    results : path, optional
        The results folder (default the repository's ``results/``).

    Returns
    -------
    contestants : list of Contestant
    missing : list of Missing
        Entries that are not landed yet (their module or stored results are
        missing) or whose stored results could not be connected, with the reason.
    """
    plant = Plant() if plant is None else plant
    chosen = ENTRIES if names is None else [get_entry(n) for n in names]
    built, missing = [], []
    for entry in chosen:
        try:
            built.append(entry.build(plant, results))
        except NotLanded as exc:
            missing.append(Missing(entry.name, entry.family, entry.chapter, f"not landed yet: {exc}"))
        except (KeyError, AttributeError, TypeError, ValueError) as exc:
            if entry.family == "model-based" and entry.redesign:
                raise
            missing.append(Missing(entry.name, entry.family, entry.chapter,
                                   f"landed, but not connected: {type(exc).__name__}: {exc}"))
    return built, missing
