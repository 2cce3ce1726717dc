"""The RL chapter's tables and figures: the variance study, report 002's Table 1, the claims.

Everything here reads a :class:`~cartpole_course.stored.rl.VarianceStudy`
(live, or stored in ``results/variance``) and plain arrays; nothing trains.
"""

from __future__ import annotations

import numpy as np

from ...params import CartPoleParams
from ...rl.nets import sample_actions
from ...rl.runtime import torch_threads
from ...rl.stats import first_index_reaching as first_reach
from ...rl.stats import mean_std, mean_std_band, moving_average
from ...rl.vecenv import CartPoleVecEnv
from ...stored.rl import VarianceStudy
from ...system.physics import step as physics_step
from .claims import Claim
from .sources import REPORT001, REPORT002, REPORT002_TABLE1

__all__ = ["baseline_claims", "discounted_returns", "finite_difference_samples", "gradient_check_sentences",
           "hotelling_t2", "linear_softmax_samples", "mc_td_claim", "mc_td_sentence", "mc_td_spread", "plot_baseline",
           "plot_drift", "plot_separation", "plot_training_curves", "plot_variance", "stabilisation_claims",
           "table1_text", "table_rows", "three_agent_range", "training_claims"]


def table_rows(study: VarianceStudy, limit=200, budgets=(200, 300, 500), agents=3) -> list:
    """Report 002 Table 1 from a study: ``agents`` different seeds per training budget.

    Row ``i`` uses seeds ``i * agents, ..., i * agents + agents - 1`` after
    ``budgets[i]`` training episodes (a seed trained for 200 episodes *is* its
    longer run stopped at 200: the first episodes do not know how many
    follow). Each agent's score is the mean ± std of its test runs.

    Returns
    -------
    list of dict
        ``budget``, ``agent`` (1, 2, ...), ``seed``, ``mean``, ``std``, ``average``
        (the row's average across agents), ``report_mean``, ``report_std``,
        ``report_average`` (report 002's numbers, when the budget is in its table).
    """
    rows = []
    for i, budget in enumerate(budgets):
        runs = study.checkpoint_scores(limit, budget)
        seeds = list(range(i * agents, (i + 1) * agents))
        means = [float(runs[s].mean()) for s in seeds]
        report = REPORT002_TABLE1.get(budget)
        for j, s in enumerate(seeds):
            rm, rs = report[0][j] if report and j < len(report[0]) else (np.nan, np.nan)
            rows.append({"budget": budget, "agent": j + 1, "seed": s, "mean": means[j],
                         "std": float(mean_std(runs[s])[1]), "average": float(np.mean(means)),
                         "report_mean": rm, "report_std": rs, "report_average": report[1] if report else np.nan})
    return rows


def table1_text(rows, all_agents, agree_rows, test_steps, eval_runs, agents=3) -> str:
    """Report 002's Table 1 beside ours, as text: one line per agent, the row averages, all seeds as agents.

    Parameters
    ----------
    rows : list of dict
        :func:`table_rows`.
    all_agents : dict
        Training budget -> every seed's mean test-run score, shape (S,).
    agree_rows : dict
        Training budget -> whether the report's row average lies in our three-agent range
        (:func:`three_agent_range`); printed in the last column.
    test_steps, eval_runs : int
        The test episodes' length and the number of runs per agent (for the header).
    """
    lines = [f"trained on 200-step episodes, tested on {test_steps} steps; agent = seed, "
             f"run = greedy test episode ({eval_runs} runs per agent)", "",
             f"{'episodes':>8s} {'agent':>5s} {'seed':>4s} | {'report 002':>15s} {'ours':>15s} | "
             f"{'avg report':>10s} {'avg ours':>9s}  {'3-agent range (ours)':>21s}  agree?"]
    for r in rows:
        B = r["budget"]
        tail = ""
        if r["agent"] == 1:
            lo, hi = three_agent_range(all_agents[B], agents)
            tail = (f"{r['report_average']:10.2f} {r['average']:9.2f}  {lo:9.1f} to {hi:9.1f}  "
                    f"{'yes' if agree_rows[B] else 'no'}")
        lines.append(f"{B:8d} {r['agent']:5d} {r['seed']:4d} | {r['report_mean']:8.2f} ± {r['report_std']:5.2f} "
                     f"{r['mean']:8.2f} ± {r['std']:5.2f} | {tail}")
    lines += ["", f"all {len(next(iter(all_agents.values())))} seeds as agents (mean ± std over agents):"]
    for B, s in all_agents.items():
        lines.append(f"{B:8d} episodes: {s.mean():6.1f} ± {s.std(ddof=1):5.1f}, "
                     f"{np.sum(s >= 475):2d}/{s.size} agents at 475 or more")
    return "\n".join(lines)


def three_agent_range(scores, agents=3, draws=20_000, seed=2, level=0.95):
    """The central ``level`` range of the average of ``agents`` agents drawn from ``scores``."""
    rng = np.random.default_rng(seed)
    means = rng.choice(np.asarray(scores, dtype=float), size=(draws, agents)).mean(axis=1)
    return tuple(np.quantile(means, [(1 - level) / 2, (1 + level) / 2]))


def plot_variance(study: VarianceStudy, window: int = 20, baseline=None, axes=None):
    """Mean ± std bands of the training curves per limit (left) and the spread of test scores (right)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=(2.2, 1), constrained_layout=True)
    ax, ax2 = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, T in enumerate(study.limits):
        mean, std = mean_std_band(study.episode_returns[T], window)
        ep = np.arange(1, mean.size + 1)
        ax.plot(ep, mean, color=colors[i], label=f"trained on {T} steps ({len(study.seeds)} seeds)")
        ax.fill_between(ep, mean - std, np.minimum(mean + std, T), color=colors[i], alpha=0.2, lw=0)
        ax.axhline(T, color=colors[i], ls=":", lw=1)
        scores = study.test_scores(T)
        jitter = np.random.default_rng(i).uniform(-0.15, 0.15, scores.size)
        ax2.plot(i + jitter, scores, "o", ms=4, color=colors[i], alpha=0.8)
        ax2.plot([i - 0.3, i + 0.3], [scores.mean()] * 2, color="k", lw=1.5)
    if baseline is not None:
        ax.axhline(baseline, color="gray", ls="--", lw=1, label="random policy (mean)")
    ax.set(xlabel="training episode", ylabel=f"return ({window}-episode mean)",
           title="training: mean ± std over seeds")
    ax.legend(loc="upper left", fontsize=8)
    ax2.set_xticks(range(len(study.limits)), [f"trained on {T}" for T in study.limits])
    ax2.set(xlim=(-0.6, len(study.limits) - 0.4), ylabel=f"mean test return ({study.test_steps} steps)",
            title="final policies, one dot per seed")
    return axes


def baseline_claims(baseline, many) -> list:
    """The reports' claims about the random policy, from about a thousand and from many episode lengths."""
    baseline, many = np.asarray(baseline, dtype=float), np.asarray(many, dtype=float)
    r84, r110 = REPORT001["random_average"], REPORT002["random_at_most"]
    sem = baseline.std(ddof=1) / np.sqrt(baseline.size)
    return [
        Claim("001", "random policy: average reward 84", "84", f"mean {baseline.mean():.1f}",
              bool(abs(baseline.mean() - r84) < 2 * sem), "a mean within 2 standard errors"),
        Claim("001", "... the same 84 read as the maximum of a plot", "84",
              f"max of the first {min(300, baseline.size)}: {baseline[:300].max():.0f}",
              bool(abs(baseline[:300].max() - r84) <= 0.25 * r84),
              "within 25 % of the longest of a few hundred episodes"),
        Claim("002", f"random policy never above 110 ({baseline.size} episodes)", "110",
              f"max {baseline.max():.0f}", bool(baseline.max() <= r110)),
        Claim("002", f"... over {many.size} episodes", "110", f"max {many.max():.0f}", bool(many.max() <= r110)),
    ]


def stabilisation_claims(study: VarianceStudy, window: int = 20) -> list:
    """Report 002's two claims on when the training curves settle: sooner for shorter limits, and in
    proportion to the limit. A curve "settles" when its mean over seeds (a ``window``-episode moving
    average) first reaches 90 % of its limit."""
    reach = {T: first_reach(mean_std_band(study.episode_returns[T], window)[0], 0.9 * T) for T in study.limits}
    out = [Claim("002", "shorter limits stabilise sooner", "yes",
                 ", ".join(f"{T}: {'never' if reach[T] is None else reach[T] + 1}" for T in study.limits),
                 None if reach[200] is None else bool(reach[500] is None or reach[200] < reach[500]),
                 "episodes until the mean curve reaches 90 % of its limit" if reach[200] is not None
                 else "the 200-step curve never reaches 90 %")]
    if None in reach.values():
        out.append(Claim("002", "... after episodes proportional to the limit", "yes", "500 never reaches 90 %",
                         None, "not measurable: the 500-step mean curve never reaches 90 % of 500"))
    else:
        ratio = (reach[500] + 1) / (reach[200] + 1)
        out.append(Claim("002", "... after episodes proportional to the limit", "x 2.5", f"ratio {ratio:.1f}",
                         bool(1.5 <= ratio <= 4), "a ratio between 1.5 and 4"))
    return out


def training_claims(study: VarianceStudy, ci_episodes, table_agree) -> list:
    """The reports' claims about trained agents, from the variance study.

    Parameters
    ----------
    study : VarianceStudy
    ci_episodes : DiffCI
        200 against 500 training episodes (report 002's generalisation claim).
    table_agree : dict
        Training budget -> whether report 002's row average lies in our three-agent range.
    """
    s500, s200 = study.test_scores(500), study.test_scores(200)
    return [
        Claim("001", "trained agent: average reward 500", "500",
              f"mean over seeds {s500.mean():.0f}, best {s500.max():.0f}", bool(s500.mean() >= 475),
              "the mean over seeds reaches 475"),
        Claim("001", "trained on 200 steps, tested on 500: 500", "500",
              f"{np.sum(s200 >= 475)}/{s200.size} seeds reach 475", bool(np.mean(s200 >= 475) >= 0.5),
              "at least half the seeds"),
        Claim("001", "repeated trainings differ", "yes", f"final scores {s500.min():.0f} to {s500.max():.0f}",
              bool(s500.max() - s500.min() > 100), "a spread of more than 100"),
        *stabilisation_claims(study),
        Claim("002", "Table 1 row averages", "3 rows",
              f"{sum(table_agree.values())}/{len(table_agree)} in our 3-agent range",
              bool(all(table_agree.values())), "every row inside the central 95 %"),
        Claim("002", "more training episodes generalise better", "yes",
              f"{ci_episodes.diff:+.0f}, 95 % CI [{ci_episodes.low:.0f}, {ci_episodes.high:.0f}]",
              True if ci_episodes.low > 0 else (None if ci_episodes.high >= 0 else False),
              "the interval excludes 0" if ci_episodes.low > 0 or ci_episodes.high < 0
              else "the interval contains 0: the data cannot tell"),
    ]


# --------------------------------------------------------------------- Monte Carlo against TD
def discounted_returns(policy, states, n, gamma, max_steps=500, seed=0, params=None) -> np.ndarray:
    r"""``n`` discounted returns of ``policy`` (sampled actions, +1 reward) from each of ``states``.

    Parameters
    ----------
    policy : PolicyNetwork
        Anything with ``probabilities(obs)`` on float32 observations of shape (N, 4).
    states : array_like, shape (M, 4)
        Start states ``[x, x_dot, theta, theta_dot]``.
    n : int
        Episodes from each state.
    gamma : float
        Discount.
    max_steps : int
        Steps before truncation.
    seed : int or tuple
        Seeds ``numpy.random.default_rng`` for the sampled actions.
    params : CartPoleParams, optional

    Returns
    -------
    ndarray, shape (M, n)
        :math:`G_0 = \sum_t \gamma^t r_t` of every episode (0 for a state that is already terminal).
    """
    import torch

    states = np.atleast_2d(np.asarray(states, dtype=float))
    m = states.shape[0]
    kw = {} if params is None else {"params": params}
    env = CartPoleVecEnv(m * n, autoreset_mode="disabled", max_episode_steps=max_steps, **kw)
    env.reset(seed=0)
    env.set_state(np.repeat(states, n, axis=0))
    alive = ~env.task.terminated(env.state)
    obs = env.state.astype(np.float32)
    rng = np.random.default_rng(seed)
    returns, discount = np.zeros(m * n), 1.0
    with torch_threads(1), torch.no_grad():  # one thread: a tiny network, and the same numbers on every machine
        for _ in range(max_steps):
            probs = policy.probabilities(torch.from_numpy(obs)).numpy()
            obs, reward, terminated, truncated, _ = env.step(sample_actions(probs, rng.random(m * n)))
            returns += discount * reward * alive
            discount *= gamma
            if np.all(terminated | truncated):
                break
    return returns.reshape(m, n)


def mc_td_spread(policy, states, n, gamma, max_steps=500, seed=0, params=None) -> dict:
    r"""The spread of Monte Carlo returns against one-step TD targets, state by state.

    The cart-pole's transition is deterministic, :math:`s' = s + \Delta t\, f(s, F_a)`,
    so the TD target :math:`y = r + \gamma v_\pi(s')` with the policy's own value
    takes one value per action, and its variance given ``s`` is
    :math:`\pi_0 \pi_1 \gamma^2 (v_\pi(s'_0) - v_\pi(s'_1))^2` (two actions).
    :math:`v_\pi(s'_a)` is estimated by ``n`` returns from :math:`s'_a`; the noise of
    those means, :math:`(\sigma_0^2 + \sigma_1^2)/n`, is subtracted from the squared
    difference (clipped at 0).

    Parameters
    ----------
    policy : PolicyNetwork
    states : array_like, shape (M, 4)
    n : int
        Episodes from each state and from each of its successors.
    gamma : float
    max_steps : int
    seed : int
    params : CartPoleParams, optional

    Returns
    -------
    dict
        ``var_mc`` (M,): the sample variance of :math:`G_0` from each state;
        ``var_td`` (M,): the TD target's variance; ``var_after`` (M,):
        :math:`\gamma^2 \sum_a \pi_a \operatorname{Var}[G \mid s'_a]`, the rest of
        the law of total variance (``var_td + var_after`` estimates ``var_mc``);
        ``pi`` (M, 2) and ``v_next`` (M, 2).
    """
    import torch

    p = CartPoleParams() if params is None else params
    states = np.atleast_2d(np.asarray(states, dtype=float))
    m = states.shape[0]
    with torch.no_grad():
        pi = policy.probabilities(torch.from_numpy(states.astype(np.float32))).numpy().astype(float)
    forces = CartPoleVecEnv(1, params=p).forces  # the force of action 0 and of action 1 (N)
    if forces.size != 2 or pi.shape != (m, 2):
        raise ValueError(f"mc_td_spread needs two actions, got forces {forces} and probabilities of shape {pi.shape}")
    after = np.stack([physics_step(states, f, p) for f in forces], axis=1)  # (M, 2, 4): s'_a = s + dt f(s, F_a)
    g_here = discounted_returns(policy, states, n, gamma, max_steps, seed=(seed, 0), params=params)
    g_next = discounted_returns(policy, after.reshape(-1, 4), n, gamma, max_steps - 1, seed=(seed, 1),
                                params=params).reshape(m, 2, n)
    v_next, var_next = g_next.mean(axis=2), g_next.var(axis=2, ddof=1)
    gap2 = np.maximum((v_next[:, 0] - v_next[:, 1]) ** 2 - var_next.sum(axis=1) / n, 0.0)
    return {"var_mc": g_here.var(axis=1, ddof=1), "var_td": pi[:, 0] * pi[:, 1] * gamma**2 * gap2,
            "var_after": gamma**2 * (pi * var_next).sum(axis=1), "pi": pi, "v_next": v_next}


def mc_td_claim(sd_ratio: float) -> Claim:
    """Report 002's claim that MC targets vary more than TD's, from the median ratio of their standard deviations."""
    return Claim("002", "MC returns vary more than TD targets", "yes",
                 f"sd(TD target) / sd(MC return): median {sd_ratio:.2f}", bool(sd_ratio < 1),
                 "same states, sampled actions; TD with the policy's own value")


def mc_td_sentence(sd_ratio: float, sd_ratio_max: float, small: float = 0.25) -> str:
    """The lab's reading of the MC-against-TD measurement, as whole sentences for each outcome.

    ``sd_ratio`` is the median over policies and states of sd(TD target) / sd(MC return), ``sd_ratio_max``
    the largest; below ``small`` the TD target's spread counts as "a small fraction" of the return's.
    The verdict is that of :func:`mc_td_claim` (the claim agrees when the median ratio is below 1).
    """
    numbers = (f"the median ratio over all policies and states is {sd_ratio:.2f}, and the largest "
               f"{sd_ratio_max:.2f}.")
    theorem = ("Verdict: the variance claim agrees, and with the policy's own value it is a theorem rather than "
               "an observation.")
    if sd_ratio < small:
        return (f"The one-step TD target's standard deviation is a small fraction of the Monte Carlo return's: "
                f"{numbers} One action changes the expected return little; the sum over the many actions that "
                f"follow changes it a lot. {theorem}")
    if sd_ratio < 1:
        return (f"The one-step TD target's standard deviation is below the Monte Carlo return's, but not a small "
                f"fraction of it: {numbers} {theorem}")
    return (f"The one-step TD target's standard deviation is not below the Monte Carlo return's in these samples: "
            f"{numbers} The law of total variance rules that out for exact values, so these estimates are too "
            "noisy to test the claim, and the table of claims records the measurement as a disagreement.")


# --------------------------------------------------------------------- the policy gradient, checked
def gradient_check_sentences(p_with, p_without, p_half, h, gradient, n, n_truncated, longest,
                             level=0.05) -> dict:
    r"""The policy-gradient check's readings, each a whole sentence for every outcome of its test.

    Parameters
    ----------
    p_with, p_without : float
        p-values of Hotelling's test of the trajectory estimator with and without the factor
        :math:`\gamma^t` against the finite differences with step ``h``.
    p_half : float
        p-value of the finite differences with step ``h / 2`` against those with ``h``.
    h : float
        The finite differences' step.
    gradient : array_like, shape (2,)
        The estimated gradient (its components for theta and theta_dot).
    n, n_truncated, longest : int
        Episodes, how many of them the time limit cut, and the longest one's steps.
    level : float
        A p-value above ``level`` means "the test cannot tell the two apart" (they agree).

    Returns
    -------
    dict of str
        ``with``, ``half``, ``cut``, ``without``, ``signs``: one or two sentences each.
    """
    g = np.asarray(gradient, dtype=float)
    out = {}
    out["with"] = (f"The trajectory estimator with the factor γᵗ and the finite differences agree "
                   f"(p = {p_with:.2f}): these episodes cannot tell them apart." if p_with > level else
                   f"The trajectory estimator with the factor γᵗ and the finite differences disagree "
                   f"(p = {p_with:.2g}): a difference this large is unlikely by chance with this many episodes, "
                   "so one of the two is biased.")
    out["half"] = (f"Halving h to {h / 2:g} changes the finite differences by less than their noise "
                   f"(p = {p_half:.2f}), so h = {h:g} is small enough for this comparison." if p_half > level else
                   f"Halving h to {h / 2:g} changes the finite differences by more than their noise "
                   f"(p = {p_half:.2g}), so at h = {h:g} they are biased, and a biased reference for the test above.")
    out["cut"] = (f"None of the {n} episodes reached the time limit (the longest lasted {longest} steps), so the "
                  "time-limit caveat above does not apply here." if n_truncated == 0 else
                  f"Of the {n} episodes, {n_truncated} reached the time limit, where q depends on the steps left "
                  "as well, and the identity holds step by step with that q.")
    out["without"] = (f"The update without the factor γᵗ disagrees with them (p = {p_without:.1e}): it "
                      "estimates another vector than the gradient." if p_without <= level else
                      f"The update without the factor γᵗ agrees with them too (p = {p_without:.2f}): at "
                      "w = 0 these episodes cannot tell it from the gradient, although the two differ in general.")
    out["signs"] = ("Both components of the gradient are positive: pushing towards the side the pole leans, and "
                    "more surely the faster it falls, makes episodes longer. A balancing policy starts from that "
                    "direction." if np.all(g > 0) else
                    f"The gradient's components are {g[0]:+.2f} (for θ) and {g[1]:+.2f} (for the angular "
                    "velocity), not both positive: at w = 0 these episodes do not reward pushing towards the side "
                    "the pole leans in both respects.")
    return out
def linear_softmax_samples(w, n, gamma, seed=0, max_steps=500, params=None) -> dict:
    r"""``n`` episodes of a two-parameter linear-softmax policy and each episode's policy-gradient samples.

    The policy pushes right with probability :math:`\pi_w(1 \mid s) = \sigma(w^\top \psi(s))`,
    :math:`\psi(s) = (\theta, \dot\theta)`, so
    :math:`\nabla_w \log \pi_w(a \mid s) = (a - \sigma(w^\top\psi(s)))\,\psi(s)`.
    Episode ``i`` starts where ``CartPoleVecEnv(n).reset(seed=seed)`` puts environment ``i``, and at
    step ``t`` pushes right when ``u[t, i] < pi_w(1 | s_t)``, ``u[t] = default_rng(seed).random(n)``
    drawn every step: two calls with the same ``seed`` and different ``w`` share their start
    states and uniform numbers (common random numbers).

    The two sums are accumulated online, by causality: :math:`\sum_t \gamma^t G_t g_t =
    \sum_k \gamma^k r_k \sum_{t \le k} g_t` and :math:`\sum_t G_t g_t = \sum_k r_k \sum_{t \le k}
    \gamma^{k-t} g_t`, with :math:`g_t = \nabla_w \log \pi_w(a_t \mid s_t)`.

    Parameters
    ----------
    w : array_like, shape (2,)
        The weights on :math:`\theta` (per rad) and :math:`\dot\theta` (per rad/s).
    n : int
        Episodes.
    gamma : float
        Discount.
    seed : int
    max_steps : int
        The time limit (truncation).
    params : CartPoleParams, optional

    Returns
    -------
    dict
        ``lr`` (n, 2): :math:`\sum_t \gamma^t G_t g_t`, one sample of :math:`\nabla J(w)`;
        ``lr_undiscounted`` (n, 2): :math:`\sum_t G_t g_t`, the update without the factor
        :math:`\gamma^t`; ``returns`` (n,): :math:`G_0`; ``lengths`` (n,) int; ``truncated`` (n,) bool.
    """
    w = np.asarray(w, dtype=float)
    if w.shape != (2,):
        raise ValueError(f"w must have shape (2,): the weights on theta and theta_dot, got shape {w.shape}")
    kw = {} if params is None else {"params": params}
    env = CartPoleVecEnv(n, autoreset_mode="disabled", max_episode_steps=max_steps, **kw)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace, decayed = np.zeros((n, 2)), np.zeros((n, 2))  # sum_{t<=k} g_t and sum_{t<=k} gamma^(k-t) g_t
    lr, lr_u, returns = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
    alive, lengths, discount = np.ones(n, dtype=bool), np.zeros(n, dtype=np.int64), 1.0
    truncated = np.zeros(n, dtype=bool)
    for _ in range(max_steps):
        u = rng.random(n)
        psi = env.state[:, 2:4]
        p = 1.0 / (1.0 + np.exp(-(psi @ w)))
        a = (u < p).astype(np.int64)
        score = np.where(alive[:, None], (a - p)[:, None] * psi, 0.0)
        trace += score
        decayed = gamma * decayed + score
        _, r, terminated, truncated, _ = env.step(a)  # r = 0 once an episode has ended
        lr += (discount * r)[:, None] * trace
        lr_u += r[:, None] * decayed
        returns += discount * r
        lengths += alive
        discount *= gamma
        alive = ~(terminated | truncated)
        if not alive.any():
            break
    return {"lr": lr, "lr_undiscounted": lr_u, "returns": returns, "lengths": lengths, "truncated": truncated}


def finite_difference_samples(w, n, gamma, h, seed=0, max_steps=500, params=None) -> np.ndarray:
    r"""Per-episode central differences :math:`(G_0(w + h e_j) - G_0(w - h e_j)) / 2h`, shape (n, 2).

    Each episode keeps its start state and uniform numbers across the four runs
    (:func:`linear_softmax_samples` with one ``seed``), so the mean over episodes estimates
    :math:`(J(w + h e_j) - J(w - h e_j)) / 2h` with far less noise than independent episodes would.
    """
    w = np.asarray(w, dtype=float)
    out = np.zeros((n, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        up = linear_softmax_samples(w + e, n, gamma, seed, max_steps, params)["returns"]
        down = linear_softmax_samples(w - e, n, gamma, seed, max_steps, params)["returns"]
        out[:, j] = (up - down) / (2 * h)
    return out


def hotelling_t2(d) -> tuple:
    r"""Hotelling's test that paired differences ``d`` (n, p) have mean zero: :math:`T^2` and its p-value.

    :math:`T^2 = n\, \bar d^\top S^{-1} \bar d` with the sample covariance :math:`S`;
    :math:`\tfrac{n - p}{p (n - 1)} T^2` follows the F distribution with ``p`` and ``n - p``
    degrees of freedom when the rows are independent normal vectors of mean zero (for large
    ``n``, whatever their distribution). With ``p = 1`` it is the square of the one-sample t test.
    """
    from scipy import stats

    d = np.asarray(d, dtype=float)
    if d.ndim != 2 or d.shape[0] <= d.shape[1]:
        raise ValueError(f"d must have shape (n, p) with n > p, got shape {d.shape}")
    n, p = d.shape
    mean = d.mean(axis=0)
    cov = np.atleast_2d(np.cov(d, rowvar=False))
    t2 = float(n * mean @ np.linalg.solve(cov, mean))
    return t2, float(stats.f.sf((n - p) / (p * (n - 1)) * t2, p, n - p))


# --------------------------------------------------------------------- more plots
def plot_baseline(lengths, mean, report_average, report_at_most, ax=None):
    """Histogram of the random policy's episode lengths, with our mean and the reports' two numbers."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 2.8), constrained_layout=True)
    lengths = np.asarray(lengths)
    ax.hist(lengths, bins=np.arange(0, 115, 3), color="C7")
    ax.axvline(mean, color="k", label=f"our mean, {mean:.1f}")
    ax.axvline(report_average, color="C3", ls="--", label=f"report 001: average {report_average:g}")
    ax.axvline(report_at_most, color="C0", ls=":", label=f"report 002: never above {report_at_most:g}")
    ax.set(xlabel="episode length (steps) = return", ylabel="episodes",
           title=f"random policy, {lengths.size} seeded test episodes")
    ax.legend(fontsize=8)
    return ax


def plot_training_curves(study: VarianceStudy, window: int = 20, baseline=None, highlight=(0, 1, 2), axes=None):
    """Every seed's training curve (a ``window``-episode moving average), one panel per episode limit.

    The seeds in ``highlight`` are drawn in colour, the mean over seeds in black,
    and ``baseline`` (the random policy's mean) as a dashed line.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, len(study.limits), figsize=(10, 3.4), constrained_layout=True)
    for ax, T in zip(np.atleast_1d(axes), study.limits):
        curves = moving_average(study.episode_returns[T], window)
        ep = np.arange(1, curves.shape[1] + 1)
        ax.plot(ep, curves.T, color="C7", lw=0.6, alpha=0.5)
        for i, k in enumerate(highlight):
            ax.plot(ep, curves[k], color=f"C{i}", lw=1.3, label=f"seed {k}")
        ax.plot(ep, curves.mean(axis=0), color="k", lw=2, label=f"mean of {len(study.seeds)} seeds")
        if baseline is not None:
            ax.axhline(baseline, color="C3", ls="--", lw=1, label="random policy")
        ax.set(xlabel="training episode", ylabel=f"return ({window}-episode mean)", ylim=(0, T * 1.05),
               title=f"episodes truncated at {T} steps")
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="upper left")
    return axes


def plot_drift(positions, dt, train_steps, x_limit=2.4, title="", ax=None):
    """Cart positions x(t) of several episodes (E, steps + 1), with the training episodes' end and the track."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 2.6), constrained_layout=True)
    positions = np.atleast_2d(positions)
    for xs in positions:
        ax.plot(np.arange(xs.size) * dt, xs, lw=0.8, color="C0", alpha=0.6)
    ax.axvline(train_steps * dt, color="k", ls=":", lw=1,
               label=f"end of a training episode ({train_steps} steps)")
    ax.axhline(x_limit, color="C3", lw=1)
    ax.axhline(-x_limit, color="C3", lw=1, label="track limits")
    ax.set(xlabel="time (s)", ylabel="cart position x (m)", title=title)
    ax.legend(fontsize=8, loc="lower left")
    return ax


def plot_separation(sizes, rates, ax=None):
    """How often an experiment of n seeds per configuration tells two configurations apart, per comparison.

    ``rates`` maps a label to the fractions (one per entry of ``sizes``) from
    :func:`~cartpole_course.rl.stats.separation_rate`.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3), constrained_layout=True)
    for label, found in rates.items():
        ax.plot(sizes, 100 * np.asarray(found), "o-", label=label)
    ax.axhline(80, color="gray", ls=":", lw=1)
    ax.set(xlabel="seeds per configuration", ylabel="experiments that tell them apart (%)", ylim=(0, 102),
           xticks=list(sizes), title="how often a 95 % bootstrap interval excludes 0")
    ax.legend(fontsize=8)
    return ax
