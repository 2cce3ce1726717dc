"""The swing-up chapter's stored study: the search's unstated choices, one at a time.

``swingup_variants`` runs the receding-horizon search of
:func:`cartpole_course.search.swing_up` from the bottom (the blog's robot,
|F| <= 1 N) four more times, each with one of the choices the blog does not
state changed: where a macro's reward is scored, the coordinates of the gains,
the search depth, and the start. Each run is a few seconds of search per
decision, too long to repeat in every build; the chapter loads the stored runs
beside its own run with the package's defaults.

Files: ``variants.npz`` with ``states_<i>`` (T + 1, 4) and ``macros_<i>`` (n,)
for variant i in ``config["variants"]`` order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control import search
from ..control.metrics import upright_time
from ..params import CartPoleParams
from ._study import Budget, Check, size, study
from ._tasks import run_tasks, task

__all__ = ["VARIANTS", "run_variant"]


@dataclass(frozen=True, kw_only=True)
class SwingupBudget(Budget):
    """swingup_variants' size: the search's horizon."""

    n_macros: int = size()
    """Macro-steps (constant-force segments) the search plans over."""


#: label -> the one change against the package's defaults (mean reward, the blog's gains, depth 4, the bottom)
VARIANTS = {
    "macro reward at its last state": {"reward_at": "end"},
    "gains in deviation coordinates": {"coordinates": "deviation"},
    "depth 3 (1,728 sequences)": {"depth": 3},
    "start at θ = π + 0.01": {"theta0_offset": 0.01},
}


def run_variant(change: dict, n_macros: int):
    """``search.swing_up`` from the bottom with one change (a value of :data:`VARIANTS`)."""
    params = CartPoleParams.blog()
    state0 = np.array([0.0, 0.0, np.pi + change.get("theta0_offset", 0.0), 0.0])
    gains = search.reference_gains(params, coordinates=change.get("coordinates", "blog"))
    kwargs = {k: v for k, v in change.items() if k in ("reward_at", "depth")}
    return search.swing_up(state0, n_macros, params, gains, **kwargs)


def decision_margin(decision) -> float:
    """How far a search decision's best value lies above the best of another first macro with a lower value.

    First macros whose best sequence ties the winner *exactly* are not counted: they reach the same value
    through the same saturated forces, so the tie (lowest index wins) holds on any CPU. A margin far above
    rounding (~1e-15) means the decision cannot change on another machine.
    """
    m = decision.values.shape[0]
    per_first = decision.values.reshape(m, -1).max(axis=1)
    lower = per_first[per_first < decision.best_value]
    return float(decision.best_value - lower.max()) if lower.size else float("inf")


def _first_margins(change: dict, states) -> float:
    """The smallest :func:`decision_margin` of the decisions taken at ``states`` (the starts of the macros)."""
    params = CartPoleParams.blog()
    gains = search.reference_gains(params, coordinates=change.get("coordinates", "blog"))
    kwargs = {k: v for k, v in change.items() if k in ("reward_at", "depth")}
    return min(decision_margin(search.forward_search(s, params, gains, **kwargs)) for s in states)


def _verify(stored):
    """The first decisions of two variants, recomputed, against the stored runs' start
    (three of the depth-3 search, one of the perturbed start: a depth-4 decision costs seconds)."""
    arrays = stored.arrays("variants")
    labels = stored.summary["config"]["variants"]
    checks = []
    for label, n in (("depth 3 (1,728 sequences)", 3), ("start at θ = π + 0.01", 1)):
        i = labels.index(label)
        again = run_variant(VARIANTS[label], n)
        margin = _first_margins(VARIANTS[label], again.states[::search.MACRO_STEPS][:n])
        checks.append(Check.within(f"{label}: the first {n} decisions' smallest margin (reward)", margin, 1e-9,
                                   np.inf, why="a decision is an argmax over sequences: it is the same on any CPU "
                                               "only if its best value beats every other first macro's by far "
                                               "more than rounding (~1e-15)"))
        checks.append(Check(f"{label}: the first {n} macros", arrays[f"macros_{i}"][:n], again.macro_indices,
                            why="each of these decisions wins by the margin checked just above"))
        checks.append(Check.close(f"{label}: the states of the first {n} s", arrays[f"states_{i}"][:len(again.states)],
                                  again.states, rtol=1e-9, atol=1e-9,
                                  why="float64 Euler steps under linear feedback for a few seconds: rounding "
                                      "(~1e-16) grows with the unstable pole (~e^(3t)) to ~1e-13 (measured 1.3e-15 "
                                      "under the foreign-CPU mode)"))
    return checks


@study("swingup_variants", chapter="ch-swingup", verify=_verify,
       book=SwingupBudget(seeds=1, n_macros=3), full=SwingupBudget(seeds=1, n_macros=25))
def run(budget: SwingupBudget, out) -> dict:
    """Four swing-ups by search, each with one unstated choice changed."""
    n_macros = budget.n_macros
    arrays, metrics = {}, {}
    dt = CartPoleParams.blog().dt
    done = run_tasks([task(run_variant, change, n_macros) for change in VARIANTS.values()], "variants")
    for i, (label, r) in enumerate(zip(VARIANTS, done)):
        arrays[f"states_{i}"], arrays[f"macros_{i}"] = r.states, r.macro_indices
        metrics[label] = {"upright_from_s": float(upright_time(np.arange(len(r.states)) * dt, r.states)),
                          "max_abs_x": float(np.abs(r.states[:, 0]).max())}
    np.savez_compressed(out / "variants.npz", **arrays)
    return {"config": {"n_macros": n_macros, "variants": list(VARIANTS), "changes": VARIANTS, "dt": dt},
            "seeds": [], "metrics": metrics}
