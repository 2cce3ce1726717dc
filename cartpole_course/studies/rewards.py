"""The reward-design chapter's studies: the reports' rewards trained with REINFORCE and tested.

``python -m cartpole_course.studies balance --full`` (and ``oscillation``,
``biased``, ``slide``, ``slide_relu``) runs a study at the reports' size and stores
it in ``results/NAME``. Each study trains ``seeds`` runs of REINFORCE
(:func:`cartpole_course.rl.train_batched`) on one reward and tests the trained
policies on the package's test episodes with the one evaluator
(:func:`cartpole_course.rl.evaluate_policies`, every policy on the same
episodes):

* ``balance``: report ``001``'s Algorithm 1 for x0 = 0 and x0 = -1;
* ``oscillation``: report ``001``'s Algorithm 2 (previous state) and "v2",
  tested on 1000-step episodes as in its Table 1;
* ``biased``: report ``002``'s Eq. 2 with C = :data:`C_BIASED`;
* ``slide``: report ``002``'s Eq. 3 with checkpoints, one-hot inputs and its
  network: two hidden layers of 12 sigmoid units (the report replaces ReLU by
  sigmoid and adds the second layer); trained on 2500-step episodes, tested on
  3000, with early stopping (the weights of the best training episode), as the
  report does for this task;
* ``slide_relu``: the same with a ReLU first layer, the network an earlier
  version of this course used, to show what the report's change does.

Report ``001`` does not say which weights it tested, and report ``002`` keeps
the best weights only for the slide task; we test the final weights elsewhere.
The slide studies test both.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..rl import TEST_SEED, ReinforceConfig, evaluate_policies, load_policies, save_policies, train, train_batched
from ..rl.analysis import checkpoints_reached, concat_results, fit_sine, turning_points
from ..rl.stats import moving_average
from ._study import PREFIX_WHY, Budget, Check, jsonable, study
from ._tasks import run_tasks, task

__all__ = ["C_BIASED", "LEARN_WINDOW", "SPECS", "SWEEP", "RewardRuns", "X_BINS", "best_run", "pick_slider",
           "run_studies", "slider", "summarise"]

C_BIASED = 1.0
"""Our choice of C for report 002's biased reward (the report leaves it open)."""

#: The trainings of each study: (label, reward, reward parameters, weights tested, network).
#: ``network`` holds ReinforceConfig fields (the slide's second layer and activation).
_SLIDE_NET = {"extra_sigmoid_layer": True, "activation": "sigmoid"}
SPECS = {
    "balance": [("x0=0", "balance", {"x0": 0.0}, ("final",), {}),
                ("x0=-1", "balance", {"x0": -1.0}, ("final",), {})],
    "oscillation": [("oscillation", "oscillation", {}, ("final",), {}),
                    ("oscillation_v2", "oscillation_v2", {}, ("final",), {})],
    "biased": [("biased", "biased", {"c": C_BIASED}, ("final",), {})],
    "slide": [("slide", "slide", {}, ("best", "final"), _SLIDE_NET)],
    "slide_relu": [("slide", "slide", {}, ("best", "final"), {"extra_sigmoid_layer": True})],
}

#: The reports' sizes (report 001 trains one model per reward; we train 10 runs).
FULL = {"balance": Budget(10, 1000, 500, 100, 500), "oscillation": Budget(10, 1000, 500, 100, 1000),
        "biased": Budget(10, 1000, 500, 100, 500), "slide": Budget(10, 2750, 2500, 100, 3000),
        "slide_relu": Budget(10, 2750, 2500, 100, 3000)}
#: What a chapter may run live.
BOOK = {"balance": Budget(4, 400, 500, 20, 500), "oscillation": Budget(4, 300, 500, 20, 1000),
        "biased": Budget(4, 400, 500, 20, 500), "slide": Budget(4, 300, 2500, 10, 3000),
        "slide_relu": Budget(4, 300, 2500, 10, 3000)}

#: Bins of the stored histograms of cart positions (m).
X_BINS = np.linspace(-2.4, 2.4, 97)


@dataclass
class RewardRuns:
    """The runs of one reward: the training (a BatchedResult) and the tests of their policies."""

    label: str
    reward: str
    reward_kwargs: dict
    budget: Budget
    result: object
    """:class:`~cartpole_course.rl.BatchedResult`."""
    tests: object
    """:class:`~cartpole_course.rl.Evaluation`, runs × test episodes."""
    weights: str
    """"final" or "best" (the weights tested)."""

    def per_run(self, name: str) -> np.ndarray:
        """A field of the tests (``"lengths"``, ``"returns"``, ``"max_speed"``, ``"states"``, ...),
        shaped (runs, test episodes, ...)."""
        return getattr(self.tests, name)

    def positions(self) -> np.ndarray:
        """Cart position after every test step of every run, pooled (NaN dropped)."""
        x = self.tests.states[:, :, 1:, 0]
        return x[np.isfinite(x)]

    def x_histograms(self) -> np.ndarray:
        """Per run: counts of the cart positions of every test step in :data:`X_BINS`, shape (runs, 96)."""
        x = self.tests.states[:, :, 1:, 0]
        return np.stack([np.histogram(xk[np.isfinite(xk)], bins=X_BINS)[0] for xk in x])


def _config(reward, kwargs, budget, network):
    return ReinforceConfig(episodes=budget.episodes, max_episode_steps=budget.max_episode_steps, reward=reward,
                           reward_kwargs=dict(kwargs), progress=False, **network)


def _test(label, reward, kwargs, budget, result, weights):
    policies = result.best_policies if weights == "best" else result.policies
    tests = evaluate_policies(policies, budget.test_episodes, TEST_SEED, reward=reward, reward_kwargs=kwargs,
                              max_episode_steps=budget.test_steps, record_states=True)
    return RewardRuns(label, reward, dict(kwargs), budget, result, tests, weights)


#: A study with a single training (biased, slide) is split into this many seed chunks, each one task
#: (the split is part of the study, not of where it runs; a chunk trains as the same batch would).
SEED_PARTS = 2


def run_studies(names, budgets=None, seed_parts: int = SEED_PARTS) -> dict:
    """Train and test the studies ``names`` together, every training one task (:func:`run_tasks`).

    A study with a single training (biased, slide) is split by seeds into
    ``seed_parts`` tasks (the results are the same as one batch's). The
    longest tasks go first.

    Returns
    -------
    dict
        Study name -> {label: RewardRuns}; the slide studies' labels are
        "best" and "final" (the weights tested, from the same training).
    """
    budgets = BOOK if budgets is None else budgets
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise ValueError(f"unknown studies {unknown}; known: {sorted(SPECS)}")
    jobs, where = [], []
    for name in names:
        b = budgets[name]
        for i, (_, reward, kwargs, _, network) in enumerate(SPECS[name]):
            parts = seed_parts if len(SPECS[name]) == 1 else 1
            for chunk in np.array_split(np.arange(b.seeds), min(parts, b.seeds)):
                cost = len(chunk) ** 0.5 * b.episodes * b.max_episode_steps
                jobs.append((cost, _config(reward, kwargs, b, network), chunk.tolist()))
                where.append((name, i))
    order = sorted(range(len(jobs)), key=lambda j: -jobs[j][0])
    results = run_tasks([task(train_batched, replace(jobs[j][1], progress=False), jobs[j][2]) for j in order],
                        "trainings (seed chunks of a single training)")
    parts = {}
    for j, res in zip(order, results):
        parts.setdefault(where[j], []).append((jobs[j][2][0], res))
    out = {}
    for name in names:
        found = out.setdefault(name, {})
        for i, (label, reward, kwargs, weights, _) in enumerate(SPECS[name]):
            result = concat_results([r for _, r in sorted(parts[(name, i)], key=lambda p: p[0])])
            for w in weights:
                key = w if len(weights) > 1 else label
                found[key] = _test(label, reward, kwargs, budgets[name], result, w)
    return out


# ----------------------------------------------------------------- summaries
LEARN_WINDOW = 50
"""Episodes in the moving average of the training curves."""
SWEEP = 1.0
"""A turn counts after a sweep of at least this many metres (:func:`~cartpole_course.rl.analysis.turning_points`)."""


def learned_at(runs: RewardRuns, fraction: float = 0.9) -> np.ndarray:
    """Per run: first episode at which the moving average of the training episode length reaches
    ``fraction`` of the step limit; ``budget.episodes + 1`` for a run that never gets there."""
    lengths = moving_average(runs.result.episode_lengths.astype(float), LEARN_WINDOW)
    hit = lengths >= fraction * runs.budget.max_episode_steps
    return np.where(hit.any(axis=1), hit.argmax(axis=1) + 1, runs.budget.episodes + 1)


def failed_runs(runs: RewardRuns, below: float = 100.0) -> int:
    """Runs whose training episodes of the last tenth last fewer than ``below`` steps on average
    (a random policy lasts about 22)."""
    tail = max(1, runs.budget.episodes // 10)
    return int(np.sum(runs.result.episode_lengths[:, -tail:].mean(axis=1) < below))


def spikiness(runs: RewardRuns) -> float:
    """Median over runs of mean |G_(e+1) - G_e| / |mean G| over the second half of training."""
    g = runs.result.episode_returns[:, runs.budget.episodes // 2:]
    return float(np.median(np.abs(np.diff(g, axis=1)).mean(axis=1) / np.abs(g.mean(axis=1))))


def slide_traces(runs: RewardRuns) -> dict:
    """Per run: checkpoints per test episode, the share of test episodes that reach the step limit,
    and, for its longest test episode, the sine fit of x(t) (NaN unless the episode covers two
    periods) and the median |x_dot| where x(t) crosses 0."""
    dt = runs.result.config.params.dt
    states, lengths = runs.per_run("states"), runs.per_run("lengths")
    out = {"checkpoints": checkpoints_reached(runs.per_run("rewards")).mean(axis=1),
           "full_length": (lengths >= runs.budget.test_steps).mean(axis=1),
           "episode": [], "r2": [], "period": [], "amplitude": [], "peak_speed": []}
    for k in range(runs.budget.seeds):
        e = int(np.argmax(lengths[k]))
        x, v = states[k, e, : lengths[k, e] + 1, 0], states[k, e, : lengths[k, e] + 1, 1]
        fit = fit_sine(dt * np.arange(x.size), x) if x.size >= 8 else None
        if fit is not None and not fit.period <= dt * x.size / 2:
            fit = None  # a drift, not an oscillation
        crossings = np.flatnonzero(np.diff(np.sign(x)) != 0)
        out["episode"].append(e)
        for key in ("r2", "period", "amplitude"):
            out[key].append(np.nan if fit is None else getattr(fit, key))
        out["peak_speed"].append(float(np.median(np.abs(v[crossings]))) if crossings.size else np.nan)
    return {k: np.asarray(v) for k, v in out.items()}


def summarise(runs: RewardRuns) -> dict:
    """The numbers of one reward's runs (arrays: one entry per run)."""
    tail = max(1, runs.budget.episodes // 10)
    out = {"budget": runs.budget.describe(), "weights": runs.weights,
           "test_length": runs.per_run("lengths").mean(axis=1),
           "test_return": runs.per_run("returns").mean(axis=1),
           "max_speed": runs.per_run("max_speed").max(axis=1),
           "train_return_last_tenth": runs.result.episode_returns[:, -tail:].mean(axis=1),
           "learned_at": learned_at(runs), "failed_runs": failed_runs(runs), "spikiness": spikiness(runs),
           "turns": turning_points(runs.per_run("states")[..., 0], SWEEP).mean(axis=1),
           "train_seconds": runs.result.seconds, "env_steps": runs.result.env_steps}
    x = runs.per_run("states")[:, :, 1:, 0].reshape(runs.budget.seeds, -1)
    target = runs.reward_kwargs.get("x0", runs.reward_kwargs.get("c"))
    if target is not None:
        d = [np.abs(xk[np.isfinite(xk)] - target) for xk in x]
        out.update(target=target, mean_x=float(np.nanmean(x)), median_distance=np.array([np.median(dk) for dk in d]),
                   within_025=np.array([np.mean(dk <= 0.25) for dk in d]))
    if runs.reward == "slide":
        out.update({f"trace_{k}": v for k, v in slide_traces(runs).items()})
    return out


def best_run(runs: RewardRuns) -> int:
    """The run with the highest mean test return."""
    return int(np.argmax(runs.per_run("returns").mean(axis=1)))


def slider(runs: RewardRuns) -> int:
    """The slide run that reaches the most checkpoints per test episode (ties: the higher test return)."""
    return pick_slider(checkpoints_reached(runs.per_run("rewards")).mean(axis=1), runs.per_run("returns").mean(axis=1))


def pick_slider(checkpoints, returns) -> int:
    """The run with the most checkpoints per test episode, ties to the higher mean test return."""
    return int(np.lexsort((np.asarray(returns), np.asarray(checkpoints)))[-1])


# ----------------------------------------------------------------- storage
def _verify(name):
    def verify(stored) -> list:
        label, reward, kwargs, weights, network = SPECS[name][0]
        budget = stored.budget
        key = weights[0] if len(weights) > 1 else label
        a = stored.arrays(key)
        n = min(30, budget.episodes)
        again = train(_config(reward, kwargs, budget.replace(episodes=n), network), seed=0)
        policy = load_policies(stored.file("policies.npz"), key)[0]
        test = evaluate_policies([policy], 3, TEST_SEED, reward=reward, reward_kwargs=kwargs,
                                 max_episode_steps=budget.test_steps).returns[0]
        return [Check.close(f"{name} {label}, seed 0, first {n} training returns", a["episode_returns"][0, :n],
                            again.episode_returns, rtol=1e-5, atol=1e-6,
                            why="sums of float32 shaped rewards over the first episodes of a seeded run: an "
                                "episode of another length would differ by a whole step's reward; rounding only "
                                "by ~1e-6 relative. " + PREFIX_WHY),
                Check.close(f"{name} {key}: stored policy of run 0, first 3 test returns", a["test_returns"][0, :3],
                            test, rtol=1e-5, atol=1e-6,
                            why="float32 sums of a stored policy's rewards over its test episodes (rounding "
                                "~1e-6); an episode of another length would differ by far more")]

    return verify


def _store(name, study_runs, out) -> dict:
    groups = {}
    for key, runs in study_runs.items():
        arrays = {"episode_returns": runs.result.episode_returns,
                  "episode_lengths": runs.result.episode_lengths.astype(np.int16),
                  "best_episode": runs.result.best_episode,
                  "test_lengths": runs.per_run("lengths").astype(np.int16),
                  "test_returns": runs.per_run("returns"), "test_max_speed": runs.per_run("max_speed"),
                  "x_histograms": runs.x_histograms().astype(np.int32)}
        if runs.reward == "slide":
            k = slider(runs)
            e = int(np.argmax(runs.per_run("lengths")[k]))
            n = int(runs.per_run("lengths")[k, e])
            arrays.update(slider=np.int64(k), slider_episode=np.int64(e),
                          slider_states=runs.per_run("states")[k, e, : n + 1],
                          slider_rewards=runs.per_run("rewards")[k, e, :n])
        np.savez_compressed(out / f"{key}.npz", **arrays)
        groups[key] = runs.result.best_policies if runs.weights == "best" else runs.result.policies
    save_policies(None, out / "policies.npz", **groups)
    first = next(iter(study_runs.values()))
    return {"config": {"reinforce": first.result.config, "specs": SPECS[name], "test_seed": TEST_SEED},
            "seeds": first.result.seeds,
            "metrics": jsonable({key: summarise(runs) for key, runs in study_runs.items()})}


def _register(name):
    def run(budget: Budget, out) -> dict:
        return _store(name, run_studies([name], {name: budget})[name], out)

    run.__doc__ = f"The reward-design chapter's {name} reward(s): REINFORCE, trained and tested."
    run.__qualname__ = f"run_{name}"
    study(name, book=BOOK[name], full=FULL[name], chapter="ch-rewards", verify=_verify(name))(run)
    return run


for _name in SPECS:
    _register(_name)
