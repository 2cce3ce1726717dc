"""The comparison chapter's tables and figures, read from the stored studies ``comparison`` and ``lqr_learning``.

:class:`ArenaResults` reads ``results/comparison`` back as
:class:`~cartpole_course.compare.Episodes` per contestant and trial, and
recomputes the leader table's estimates (:func:`cartpole_course.compare.summarize`)
from the stored per-episode arrays, with seed-level intervals for the learned
rows; the plots draw a grid of basin maps, success against each change of the
plant, a small-multiples profile of the contestants and the learning curves of
the linear policies. Nothing here trains or simulates.
"""

from __future__ import annotations

import warnings

import numpy as np

from ...compare import BALANCE_COLUMNS, SWINGUP_COLUMNS, Missing, summarize
from ...studies.comparison import episodes_from, key

__all__ = ["ArenaResults", "SWINGUP_ROWS", "best_of", "cost_rows", "learned_wins", "mean_success", "plot_basins",
           "plot_learning", "plot_profile", "plot_robustness"]

FAMILY_COLOURS = {"model-based": "tab:blue", "learned": "tab:orange", "analysis": "tab:green", "floor": "0.5"}


class ArenaResults:
    """The stored ``comparison`` study, as the chapter reads it.

    Parameters
    ----------
    stored : StoredStudy
        ``load_results("comparison")``.
    """

    def __init__(self, stored):
        self.stored = stored
        cfg = stored.summary["config"]
        self.rows = cfg["contestants"]
        self.names = [r["name"] for r in self.rows]
        self.missing = [Missing(**m) for m in cfg["missing"]]
        self.config = cfg
        self.dt = cfg["plant"]["params"]["dt"]
        self._arrays = {}

    def row(self, name: str) -> dict:
        return self.rows[self.names.index(name)]

    def arrays(self, trial: str) -> dict:
        if trial not in self._arrays:
            self._arrays[trial] = self.stored.arrays(trial)
        return self._arrays[trial]

    def has(self, trial: str, name: str) -> bool:
        return f"{key(name)}__lengths" in self.arrays(trial)

    def episodes(self, trial: str, name: str):
        """One contestant's stored :class:`~cartpole_course.compare.Episodes` of ``trial``."""
        return episodes_from(self.arrays(trial), name, trial)

    def resampled_over(self, name: str) -> str:
        """What a row's interval resamples: ``"seeds"`` (then the starts) for a learned row, else ``"starts"``.

        A learned row pools several trainings, and a new experiment would draw
        new seeds; a controller is one design, so only its starts vary.
        """
        return "seeds" if self.row(name)["family"] == "learned" else "starts"

    def summaries(self, trial: str, names=None, n_boot: int = 2000, seed: int = 0) -> dict:
        """name -> {column -> Estimate} for the contestants that played ``trial``.

        The intervals of learned rows are two-level (seeds, then starts), the
        others' resample the starts (:meth:`resampled_over`).
        """
        cols = SWINGUP_COLUMNS if trial == "swingup" else BALANCE_COLUMNS
        names = self.names if names is None else names
        return {n: summarize(self.episodes(trial, n), self.dt, cols, n_boot, seed, over=self.resampled_over(n))
                for n in names if self.has(trial, n)}

    def basin(self, name: str) -> np.ndarray:
        """Fraction of members that succeed from each grid start, shape (grid, grid) (θ rows, θ̇ columns)."""
        g = self.config["grid"]
        s = self.arrays("basin")[f"{key(name)}__success"]
        return s.mean(axis=0).reshape(g, g)

    def robustness(self, change: str) -> dict:
        """row -> success rate at each level, shape (levels,)."""
        return {row: np.asarray(v) for row, v in self.stored.metrics["robustness"][change].items()}


def plot_basins(results: ArenaResults, names, ncols: int = 4):
    """A grid of basin maps, one per contestant: the fraction of members that succeed from each (θ, θ̇)."""
    import matplotlib.pyplot as plt

    g = results.config["grid"]
    theta = np.linspace(-np.pi, np.pi, g)
    omega = np.linspace(-8.0, 8.0, g)
    nrows = -(-len(names) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(2.6 * ncols, 2.3 * nrows), sharex=True, sharey=True,
                             layout="constrained", squeeze=False)
    for ax, name in zip(axes.flat, names):
        frac = results.basin(name)
        im = ax.pcolormesh(theta, omega, frac.T, vmin=0, vmax=1, cmap="Blues", shading="nearest")
        ax.set_title(f"{name}: {100 * frac.mean():.1f} %", fontsize=8)
        ax.plot(0, 0, "r+", markersize=5)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(r"$\theta_0$ (rad)")
    for ax in axes[:, 0]:
        ax.set_ylabel(r"$\dot\theta_0$ (rad/s)")
    fig.colorbar(im, ax=axes, shrink=0.6, label="fraction of members that succeed")
    return fig


def plot_robustness(results: ArenaResults, names, changes=None):
    """Success rate against each change of the plant, one curve per contestant (dashed: redesigned)."""
    import matplotlib.pyplot as plt

    changes = results.config["changes"] if changes is None else changes
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), layout="constrained")
    cmap = plt.get_cmap("tab20")
    colour = {n: cmap(i % 20) for i, n in enumerate(names)}
    for ax, ch in zip(axes.flat, changes):
        curves = results.robustness(ch["name"])
        x = np.asarray(ch["levels"], dtype=float)
        for row, y in curves.items():
            base = row.replace(", redesigned", "")
            if base not in colour:
                continue
            redesigned = row.endswith("redesigned")
            ax.plot(x, 100 * y, marker="o", markersize=3, linestyle="--" if redesigned else "-",
                    color=colour[base], label=row if not redesigned or ch is changes[0] else None, linewidth=1.2)
        ax.set_title(ch["name"])
        ax.set_xlabel(ch["unit"])
        if ch["field"] in ("mass_pole", "length", "mass_cart"):
            ax.set_xscale("log", base=2)
            ax.set_xticks(x, [f"{v:g}" for v in x])
        ax.set_ylim(-3, 103)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("success %")
    axes[1, 0].set_ylabel("success %")
    handles, labels = [], []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize="small")
    return fig


def plot_profile(summaries: dict, columns=BALANCE_COLUMNS, families=None):
    """Small multiples: one panel per measure, one bar per contestant (with its interval)."""
    import matplotlib.pyplot as plt

    names = list(summaries)
    fig, axes = plt.subplots(1, len(columns), figsize=(2.1 * len(columns), 0.32 * len(names) + 1.2),
                             sharey=True, layout="constrained")
    y = np.arange(len(names))
    for ax, c in zip(axes, columns):
        est = [summaries[n][c.key] for n in names]
        v = np.array([e.value for e in est])
        lo = np.array([e.low for e in est])
        hi = np.array([e.high for e in est])
        colours = [FAMILY_COLOURS.get((families or {}).get(n, ""), "tab:gray") for n in names]
        ax.barh(y, np.nan_to_num(v), color=colours, alpha=0.8)
        err = np.vstack([np.nan_to_num(v - lo), np.nan_to_num(hi - v)])
        ax.errorbar(np.nan_to_num(v), y, xerr=err, fmt="none", ecolor="k", elinewidth=0.8)
        ax.set_title(f"{c.label}\n({'higher' if c.better == 'max' else 'lower'} is better)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_yticks(y, names, fontsize=7)
    axes[0].invert_yaxis()
    return fig


def plot_learning(stored):
    """Cost gap and distance to K_inf against environment steps: median and quartiles over seeds."""
    import matplotlib.pyplot as plt

    a = stored.arrays("lqr_learning")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    for name, label, colour in (("random_search", "random search", "tab:orange"),
                                ("linear_reinforce", "linear REINFORCE", "tab:red")):
        steps = a[f"{name}_env_steps"]
        for ax, what in zip(axes, ("gap", "distance")):
            vals = np.where(np.isfinite(a[f"{name}_{what}"]), a[f"{name}_{what}"], np.nan)
            with warnings.catch_warnings():  # an iteration where every seed's gain is unstable has no quartiles
                warnings.simplefilter("ignore", RuntimeWarning)
                q1, med, q3 = np.nanpercentile(vals, [25, 50, 75], axis=0)
            ax.plot(steps, med, color=colour, label=f"{label} (median of {vals.shape[0]} seeds)")
            ax.fill_between(steps, q1, q3, color=colour, alpha=0.2)
    n = a["identify_steps"]
    for ax, what in zip(axes, ("gap", "distance")):
        vals = a[f"identify_{what}"]
        ax.plot(n, np.nanmedian(vals, axis=1), "s-", color="tab:blue", markersize=4,
                label="fitted model + Riccati (median)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("environment steps")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(r"cost gap $(C(K) - C^*)/C^*$")
    axes[1].set_ylabel(r"$\|K - K_\infty\| / \|K_\infty\|$")
    axes[0].legend(fontsize="small")
    return fig


# ------------------------------------------------------------------ tables for the prose
#: The swing-up chapter's and the LQR-trees chapter's controllers, and the blog's actor-critic (its task
#: has no angle limit): the rows for which a swing-up from hanging is the task they were made for.
SWINGUP_ROWS = ("energy shaping", "search", "LQR-tree", "actor-critic (blog)")


def cost_rows(results: ArenaResults) -> list:
    """One row per contestant: µs per decision (stored), what it needed, its algorithm file's lines of code."""
    us = results.stored.metrics["decision_us"]
    rows = []
    for r in results.rows:
        n = r["needs"]
        if n["model"]:
            needed = "model + derivatives" if n["derivatives"] else "model"
        else:
            steps = n["env_steps"]
            secs = n["train_seconds"]
            needed = ("nothing (floor)" if steps is None else
                      f"{steps:,.0f} env steps" + (f", {secs:,.0f} s training" if secs else ""))
        rows.append([r["name"], r["family"], f"{us[r['name']]:,.0f}", needed, r["source"], r["lines_of_code"]])
    return rows


def mean_success(results: ArenaResults, name: str, changes=None) -> float:
    """A row's success rate averaged over every level of every change (the robustness summary)."""
    changes = [c["name"] for c in results.config["changes"]] if changes is None else changes
    vals = [np.mean(results.robustness(c)[name]) for c in changes if name in results.robustness(c)]
    return float(np.mean(vals)) if vals else float("nan")


def best_of(summaries: dict, names, key: str, better: str = "max"):
    """(name, value) of the best row among ``names`` in column ``key``."""
    vals = {n: summaries[n][key].value for n in names if n in summaries and np.isfinite(summaries[n][key].value)}
    pick = max(vals, key=vals.get) if better == "max" else min(vals, key=vals.get)
    return pick, vals[pick]


def learned_wins(best: dict, learned) -> tuple:
    """The columns a learned row wins outright, and those in which it only ties for best.

    Parameters
    ----------
    best : dict
        Column key -> the names of the rows with the best value, ties included
        (:func:`cartpole_course.compare.best_rows`).
    learned : iterable of str
        The names of the learned rows.

    Returns
    -------
    (list of str, list of str)
        The keys of the columns won, and of those tied. A tie is not a win: a
        column is won only if every row that shares its best value is learned.
    """
    learned = set(learned)
    reached = [k for k, names in best.items() if learned & set(names)]
    won = [k for k in reached if set(best[k]) <= learned]
    return won, [k for k in reached if k not in won]
