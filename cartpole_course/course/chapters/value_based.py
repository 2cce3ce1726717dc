"""Plots and tables of the value-based chapter, drawn from the stored studies (and live runs).

The studies are in :mod:`cartpole_course.studies.value_based` and
:mod:`cartpole_course.studies.value_based_report004`; the claims tables use
:mod:`cartpole_course.chapters.claims`.
"""

from __future__ import annotations

import numpy as np

from ...studies.value_based import BOOK_FIGURE_10_4
from ...studies.value_based_report004 import APPLIES, FAILURE, HYPOTHESES
from ...rl import SarsaConfig, SarsaPolicy
from .claims import Claim

__all__ = ["REPORT_SARSA_EPISODES", "base_failures", "cost_to_go_grid", "decay_sentences", "failing_settings",
           "mountain_car_claims", "placeholders", "plot_cost_to_go", "plot_tilings", "q_learning_sentences",
           "report004_claims", "report004_rows", "report004_table", "solve_rows", "stored"]


def stored(name):
    """The stored study ``name``, or None after printing which command stores it."""
    from ...studies import load_results

    try:
        return load_results(name)
    except FileNotFoundError:
        print(f"results/{name} is not stored in this copy of the course: "
              f"`python -m cartpole_course.studies {name} --full` makes it.")
        return None


def placeholders(*names) -> None:
    """Glue "(not stored)" for the prose's numbers of a study that is not stored."""
    from myst_nb import glue

    for name in names:
        glue(name, "(not stored)", display=False)


def plot_tilings(ax, coder, state, tilings=(0, 1, 2, 3)):
    """Draw the tile boundaries of a few tilings of a 2-d coder, and the tile of ``state`` in each."""
    from matplotlib.patches import Rectangle

    colors = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C7"]
    for t in tilings:
        c = colors[t % len(colors)]
        for i, line in ((0, ax.axvline), (1, ax.axhline)):
            edges = coder.low[i] + (np.arange(coder.tiles_per_dim[i] + 2) - coder.offsets[t, i]) * coder.width[i]
            for e in edges:
                if coder.low[i] <= e <= coder.high[i]:
                    line(e, color=c, lw=0.8, alpha=0.6)
        corner = coder.low + (coder.coordinates(state)[t] - coder.offsets[t]) * coder.width
        ax.add_patch(Rectangle(corner, *coder.width, color=c, alpha=0.25, label=f"tiling {t}"))
    ax.plot(*state, "k*", ms=12)
    ax.set(xlim=(coder.low[0], coder.high[0]), ylim=(coder.low[1], coder.high[1]))


def cost_to_go_grid(weights, nx=91, nv=71):
    """MountainCar's cost-to-go −max_a q̂ on a grid: (x, v, cost), each shape (nv, nx)."""
    policy = SarsaPolicy(weights, SarsaConfig().tile_coder(), "MountainCar-v0")
    x, v = np.meshgrid(np.linspace(-1.2, 0.6, nx), np.linspace(-0.07, 0.07, nv))
    grid = np.stack([x, v], -1).reshape(-1, 2).astype(np.float32)
    return x, v, policy.cost_to_go(grid).reshape(x.shape)


def plot_cost_to_go(ax, weights, title):
    x, v, cost = cost_to_go_grid(weights)
    im = ax.pcolormesh(x, v, cost, cmap="viridis", shading="auto")
    ax.set(title=title, xlabel="position", ylabel="velocity")
    return im


# ------------------------------------------------------------ claims
def mountain_car_claims(mc, sweep, mc_episodes) -> list:
    """Sutton and Barto's MountainCar results beside the stored studies' (``mc``, ``sweep``: metrics dicts).

    ``mc_episodes`` is the length of the stored Figure 10.2 runs (the book's are 500 episodes).
    """
    m = mc
    a01, a05 = m["n=1 alpha=0.1/8"], m["n=1 alpha=0.5/8"]
    n8 = m["n=8 alpha=0.3/8"]
    best_n = sweep["best_n"]
    long_enough = mc_episodes >= 500
    return [
        Claim("S&B 10.2", "alpha = 0.5/8 learns faster than 0.1/8 (first 50 episodes)", "faster",
              f"{a05['first_50']:.0f} vs {a01['first_50']:.0f} steps", a05["first_50"] < a01["first_50"]),
        Claim("S&B 10.2", "every alpha ends near the optimum (after 500 episodes the book's curves are at "
              "about 100-200 steps)", "100-200", f"{min(v['last_50'] for v in m.values()):.0f}-"
              f"{max(v['last_50'] for v in m.values()):.0f}",
              all(100 <= v["last_50"] <= 200 for v in m.values()) if long_enough else None,
              "mean of our last 50 episodes" + ("" if long_enough else
                                                f"; our runs stop at {mc_episodes} episodes, so this is untested")),
        Claim("S&B 10.3", "n = 8 (alpha = 0.3/8) learns faster than n = 1 (alpha = 0.5/8)", "faster",
              f"{n8['first_50']:.0f} vs {a05['first_50']:.0f} steps", n8["first_50"] < a05["first_50"],
              "mean steps over the first 50 episodes"),
        Claim("S&B 10.4", "an intermediate n is best", f"n = {BOOK_FIGURE_10_4['best_n']}", f"n = {best_n}",
              best_n not in (1, 16)),
        Claim("S&B 10.4", "the best n is 4 (the figure's caption)", "4", str(best_n), best_n == BOOK_FIGURE_10_4["best_n"]),
    ]


# -------------------------------------------------------- three environments
def solve_rows(metrics) -> str:
    """The per-environment table of the ``sarsa_solve`` study."""
    lines = [f"{'environment':16s} {'threshold':>9s} {'seeds there':>11s} {'episodes to threshold, per seed':40s} "
             f"{'final greedy test (mean of seeds)':>10s}"]
    for env_id, m in metrics.items():
        reach = ", ".join("-" if r is None else str(r) for r in m["episodes_to_threshold"])
        there = sum(r is not None for r in m["episodes_to_threshold"])
        lines.append(f"{env_id:16s} {m['threshold']:9.0f} {there:>5d} of {len(m['episodes_to_threshold']):<3d} "
                     f"{reach:40s} {np.mean(m['final_test_mean']):10.1f}")
    return "\n".join(lines)


# ----------------------------------------------------------- Q-learning against SARSA
def q_learning_sentences(test_sarsa, test_q, ci, value_sarsa, value_q, value_random, random_length, seeds) -> dict:
    """The reading of the live Q-learning-against-SARSA runs, each a whole sentence for every outcome.

    Parameters
    ----------
    test_sarsa, test_q : float
        Mean greedy test return of each learner's policies (mean over seeds).
    ci : DiffCI
        Paired bootstrap interval of Q-learning minus SARSA, greedy test.
    value_sarsa, value_q : float
        Each learner's mean ``max_a q-hat`` at the test episodes' start states.
    value_random, random_length : float
        The random behaviour's measured discounted return from the start, and its mean episode length.
    seeds : int

    Returns
    -------
    dict of str
        ``verdict``, ``sarsa_value``, ``q_value``, ``both`` (one after the other in the text) and
        ``summary`` (for the chapter's closing paragraph).
    """
    tests = f"greedy tests {test_q:.0f} against {test_sarsa:.0f} steps over {seeds} seeds"
    if ci.low > 0:
        verdict = "So Q-learning's greedy policies balance longer. The values the two learned say why."
        summary = ("From the same random pushing on CartPole, Q-learning's greedy policies balance longer than "
                   f"SARSA's ({tests}).")
    elif ci.high < 0:
        verdict = ("So SARSA's greedy policies balance longer, against the expectation that Q-learning's target, "
                   "aimed at the optimal values, gives the better greedy policy. The values the two learned are "
                   "these.")
        summary = ("From the same random pushing on CartPole, SARSA's greedy policies balance longer than "
                   f"Q-learning's ({tests}, Q-learning first).")
    else:
        verdict = ("So the data cannot tell the two learners' greedy policies apart. The values the two learned "
                   "are these.")
        summary = ("From the same random pushing on CartPole, the data cannot tell the two learners' greedy policies "
                   f"apart ({tests}, Q-learning first).")
    if value_sarsa < value_random:
        sarsa_value = (f"SARSA's estimate at the start states, {value_sarsa:.1f} on average, is heading for the random "
                       f"behaviour's own value there, whose measured discounted return is {value_random:.1f}: it "
                       "started at zero and has not got there yet, and that value, not more, is what its target "
                       "estimates.")
    else:
        sarsa_value = (f"SARSA's estimate at the start states, {value_sarsa:.1f} on average, has reached the random "
                       f"behaviour's own value there, whose measured discounted return is {value_random:.1f}: that "
                       "value is what its target estimates.")
    q_value = (f"Q-learning's, {value_q:.1f}, is already above the random behaviour's value: it estimates the value "
               "of a better policy, one it has never followed." if value_q > value_random else
               f"Q-learning's, {value_q:.1f}, is not above the random behaviour's value yet, though its target aims "
               "at the optimal values, those of a better policy.")
    both = (f"Both greedy policies balance far longer than the random pushing that trained them "
            f"({random_length:.0f} steps an episode)." if min(test_sarsa, test_q) >= 2 * random_length else
            f"The two greedy policies do not both balance far longer (twice as long or more) than the random "
            f"pushing that trained them ({random_length:.0f} steps an episode): SARSA's {test_sarsa:.0f}, "
            f"Q-learning's {test_q:.0f}.")
    return {"verdict": verdict, "sarsa_value": sarsa_value, "q_value": q_value, "both": both, "summary": summary}


# ----------------------------------------------------------- report 004
def report004_claims(r4) -> list:
    """Report 004's SARSA results beside our working SARSA's, measured as the report measures them.

    ``r4`` is the stored ``sarsa_report004`` study: its "base" rows are our working configurations, trained
    as long as that study trains, scored by the mean training return of the last 50 episodes.
    """
    last = r4.metrics["last_50"]

    def ours(env_id):
        return float(last[f"{env_id}/base"]["mean"])

    episodes = r4.summary["config"]["episodes"]
    seeds = r4.budget.seeds
    note = f"our mean training return over episodes {episodes - 49}-{episodes}, {seeds} seeds"
    # how much smaller than the report's runs each verdict is read (its section 5.3.1: CartPole "within 500
    # episodes"; no episode count for its SARSA on the other two, no number of SARSA runs)
    cart = (f"; {seeds} seeds x {episodes} episodes, {episodes / REPORT_SARSA_EPISODES:.0%} of the report's "
            f"{REPORT_SARSA_EPISODES} episodes")
    other = f"; {seeds} seeds x {episodes} episodes (the report gives no episode count here)"
    return [
        Claim("004", "SARSA's best CartPole model plateaus near 25 (peaks near 50)",
              "'a platue around 25 sum of rewards'", f"{ours('CartPole-v1'):.0f}",
              ours("CartPole-v1") <= FAILURE["CartPole-v1"], note + cart),
        Claim("004", "SARSA does not improve on MountainCar",
              "'completely unable to learn to improve performance'", f"{ours('MountainCar-v0'):.1f}",
              ours("MountainCar-v0") <= FAILURE["MountainCar-v0"], note + other),
        Claim("004", "SARSA does poorly on Acrobot: at best a brief spike to about -290",
              "'a brief spike in performance to around -290'", f"{ours('Acrobot-v1'):.1f}",
              ours("Acrobot-v1") <= FAILURE["Acrobot-v1"], note + other),
    ]


#: Report 004's SARSA training length on CartPole (its section 5.3.1: "within 500 episodes").
REPORT_SARSA_EPISODES = 500


def report004_rows(stored) -> list:
    """One row per (environment, hypothesis): their setting, ours, our base's result, theirs alone, the verdict."""
    last = stored.metrics["last_50"]
    rows = []
    for env_id in FAILURE:
        base = last[f"{env_id}/base"]["mean"]
        for name, (theirs, ours, _) in HYPOTHESES.items():
            if env_id not in APPLIES.get(name, (env_id,)):
                continue
            entry = last[f"{env_id}/{name}"]
            rows.append({"environment": env_id, "hypothesis": name, "theirs": theirs, "ours": ours,
                         "ours_result": base, "theirs_result": entry["mean"], "failure": entry["failure"]})
    return rows


def report004_table(stored) -> str:
    rows = report004_rows(stored)
    head = f"{'environment':15s} {'setting':13s} {'report 004':52s} {'ours':30s} {'ours':>7s} {'theirs':>7s}  failure?"
    out = [head, "-" * len(head)]
    for r in rows:
        out.append(f"{r['environment']:15s} {r['hypothesis']:13s} {r['theirs']:52s} {r['ours']:30s} "
                   f"{r['ours_result']:7.1f} {r['theirs_result']:7.1f}  {'yes' if r['failure'] else 'no'}")
    out.append(f"(mean training return of the last 50 episodes; 'failure' = at most the report's level "
               f"{FAILURE} on every seed)")
    return "\n".join(out)


def failing_settings(rows) -> tuple:
    """The settings of report 004 that alone turn our working SARSA into the report's failure.

    ``rows`` is :func:`report004_rows`; a row's ``failure`` is the stored study's verdict (the mean training
    return of the last 50 episodes at most the report's level on every seed). Returns two sorted lists: the
    settings that fail on at least one environment, and those that fail on every environment where they apply.
    """
    alone = sorted({r["hypothesis"] for r in rows if r["failure"]})
    everywhere = [h for h in alone if all(r["failure"] for r in rows if r["hypothesis"] == h)]
    return alone, everywhere


def base_failures(stored) -> list:
    """The environments on which our own working configuration (the "base" rows) fails as the report's did."""
    return [key.split("/")[0] for key, entry in stored.metrics["last_50"].items()
            if key.endswith("/base") and entry["failure"]]


def _environments(names) -> str:
    """The environments in words: 'none of the environments', 'A', 'A and B' or 'A, B and C'."""
    names = list(names)
    if not names:
        return "none of the environments"
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def decay_sentences(per_step_fails, per_episode_fails) -> tuple:
    """The two readings of report 004's step-size schedule, as whole sentences: (the lab's, the summary's).

    ``per_step_fails`` and ``per_episode_fails`` list the environments (short names) on which the schedule
    reproduces the failure when the step size shrinks after every update and after every episode.
    """
    step, episode = _environments(per_step_fails), _environments(per_episode_fails)
    reading = ("so both readings give the same verdict" if list(per_step_fails) == list(per_episode_fails) else
               "so the verdict on the report's step-size schedule depends on which of its two sentences one follows")
    return (f"Read per update (the stored row), the schedule reproduces the failure on {step}; read per episode, "
            f"on {episode}, {reading}.",
            f'The report\'s step-size schedule reproduces the failure on {step} read "after each step", and on '
            f'{episode} read "after each epoch".')
