"""The reward-design chapter's claims table and figures, from the studies' numbers.

The studies (:mod:`cartpole_course.studies.rewards`) store, for every
trained reward, ``summarise(runs)`` as their metrics and the per-run arrays in
``results/NAME/LABEL.npz``. The functions here read those (stored, or live at
a smaller budget) and never train.
"""

from __future__ import annotations

import numpy as np

from ...studies.rewards import LEARN_WINDOW, SWEEP, X_BINS, pick_slider
from ...rl import TEST_SEED, SlideReward, evaluate_policies
from ...rl.stats import bootstrap_diff_ci, mean_std_band, moving_average
from .claims import Claim
from .sources import REPORT001, REPORT001_TABLE1, REPORT002

__all__ = ["SLIDE_BONUS", "SLIDE_SPEED_BAND", "SLIDE_STEP_MAX", "activation_claims", "as_arrays", "balance_claims",
           "biased_claims", "claims", "oscillation_claims", "slide_claims",
           "oscillation_table", "per_run_table", "phase_claim", "plot_band", "plot_histograms", "plot_run_histograms",
           "plot_runs", "plot_trace", "shaping_returns", "shaping_verdict", "silent_units", "slide_phases",
           "slide_table"]

#: How far (m/s) the slider's speed at x = 0 may be from report 002's "close to 1.5" and still agree.
SLIDE_SPEED_BAND = 0.3

#: Eq. 3 without its checkpoint bonus pays at most this much a step: 4 - |C_k - x| <= 4, plus 1 for speed.
SLIDE_STEP_MAX = 5.0
#: Eq. 3's bonus for reaching the current checkpoint.
SLIDE_BONUS = 500.0


def as_arrays(summary: dict) -> dict:
    """A study's summary with its per-run lists as float arrays (JSON null -> NaN)."""
    out = {}
    for k, v in summary.items():
        if isinstance(v, list):
            out[k] = np.array([np.nan if x is None else x for x in v], dtype=float)
        else:
            out[k] = v
    return out


def claims(summaries: dict, budgets: dict) -> list:
    """The reports' reward-design claims beside ours: a list of :class:`~cartpole_course.chapters.claims.Claim`.

    Parameters
    ----------
    summaries : dict
        Study name -> {label: summary} (the stored metrics, or ``summarise`` of live runs).
    budgets : dict
        Study name -> Budget that produced them (a claim about long training
        cannot be tested on a short budget, and says so).

    The rows of each study come from :func:`balance_claims`,
    :func:`oscillation_claims`, :func:`biased_claims` and :func:`slide_claims`.
    """
    out = []
    s = {name: {label: as_arrays(v) for label, v in labels.items()} for name, labels in summaries.items()}
    if "balance" in s:
        out += balance_claims(s["balance"]["x0=0"], s["balance"]["x0=-1"], budgets["balance"].episodes)
    if "oscillation" in s:
        out += oscillation_claims(s["oscillation"]["oscillation"], s["oscillation"]["oscillation_v2"],
                                  budgets["oscillation"].seeds)
    if "biased" in s:
        out += biased_claims(s["biased"]["biased"])
    # "slide" is our reading of report 002's network (it does not say which layers become sigmoid)
    for name, tag in (("slide", "sigmoid, sigmoid: our reading"), ("slide_relu", "ReLU first layer")):
        if name in s:
            out += slide_claims(s[name]["best"], s[name]["final"], tag)
    return out


def balance_claims(b0: dict, b1: dict, n: int) -> list:
    """Report 001's balancing claims, from the summaries (``as_arrays``) of x0 = 0 and x0 = -1 after ``n`` episodes."""
    out = []
    m0, m1 = np.median(b0["learned_at"]), np.median(b1["learned_at"])

    def ep(m):
        return f"> {n}" if m > n else f"{m:.0f}"

    short = f"{n} training episodes are too few to test it"
    out.append(Claim("001", "x0 = 0: a good policy by episode ~400", "~400", f"median {ep(m0)}",
                     bool(m0 <= 1.25 * REPORT001["balance_learned_x0_0"]) if n >= 400 else None,
                     "within 25 %" if n >= 400 else short))
    out.append(Claim("001", "x0 = -1 learns more slowly", "~800 vs ~400", f"{ep(m1)} vs {ep(m0)}",
                     bool(m1 > m0) if min(m0, m1) <= n else None,
                     "median episode learned" if min(m0, m1) <= n else "neither learned within the budget"))
    r0, r1 = np.median(b0["test_return"]), np.median(b1["test_return"])
    target = REPORT001["balance_test_return"]
    out.append(Claim("001", "test return ~333 (500 steps), both x0", "~333", f"{r0:.0f} / {r1:.0f}",
                     bool(all(abs(r - target) <= 0.2 * target for r in (r0, r1))), "within 20 %"))
    l0, l1 = np.median(b0["test_length"]), np.median(b1["test_length"])
    out.append(Claim("001", "test episodes last 500 steps, both x0", "500", f"{l0:.0f} / {l1:.0f}",
                     bool(min(l0, l1) >= 490), "median at least 490"))
    d0, d1 = np.median(b0["median_distance"]), np.median(b1["median_distance"])
    out.append(Claim("001", "the cart stays near x0 (the goal)", "-", f"|x - x0| {d0:.2f} / {d1:.2f} m",
                     bool(max(d0, d1) < 0.5), "median distance below 0.5 m"))
    return out


def oscillation_claims(a: dict, v2: dict, runs: int) -> list:
    """Report 001's claims on its two oscillation rewards, from the summaries of Algorithm 2 (``a``) and v2."""
    out = []
    (ra, la_r), (rv, lv_r) = REPORT001_TABLE1["oscillation"], REPORT001_TABLE1["oscillation_v2"]
    sa, sv = np.median(a["max_speed"]), np.median(v2["max_speed"])
    out.append(Claim("001", "Alg. 2 reaches a higher top speed than v2", f"{ra:.2f} vs {rv:.2f} m/s",
                     f"{sa:.2f} vs {sv:.2f} m/s", bool(sa > sv), "medians over runs"))
    la, lv = np.median(a["test_length"]), np.median(v2["test_length"])
    ci = bootstrap_diff_ci(v2["test_length"], a["test_length"], statistic="median")  # median(Alg. 2) - median(v2)
    out.append(Claim("001", "Alg. 2's test episodes are shorter (of 1000)", f"{la_r:.0f} vs {lv_r:.0f}",
                     f"{la:.0f} vs {lv:.0f}: difference {ci.diff:+.0f} [{ci.low:+.0f}, {ci.high:+.0f}]",
                     True if ci.high < 0 else (False if ci.low > 0 else None),
                     "medians over runs; 95 % bootstrap interval of the difference (seed 0)"
                     + ("; it includes 0: consistent with no difference" if ci.low <= 0 <= ci.high else "")))
    out.append(Claim("001", "some Alg. 2 trainings fail completely", "some of 10",
                     f"{a['failed_runs']} of {runs}", bool(a["failed_runs"] >= 1),
                     "last tenth of training below 100 steps"))
    ta, tv = np.median(a["turns"]), np.median(v2["turns"])
    out.append(Claim("001", f"both make the cart turn after a {SWEEP:g} m sweep", "yes",
                     f"{ta:.1f} / {tv:.1f} turns per test", bool(min(ta, tv) >= 1), "median at least 1"))
    out.append(Claim("001", "v2's training curve is spikier", "-",
                     f"{v2['spikiness']:.2f} vs {a['spikiness']:.2f}", bool(v2["spikiness"] > a["spikiness"]),
                     "mean jump between episodes / mean return"))
    return out


def biased_claims(bz: dict) -> list:
    """Report 002's biased reward: does the cart stay near C? From the summary of the biased runs."""
    w = np.median(bz["within_025"])
    return [Claim("002", f"biased (C = {bz['target']:g}): the cart stays near C", "-",
                  f"{100 * w:.0f} % of the time within 0.25 m", bool(w >= 0.5), "median run at least half")]


def slide_claims(sb: dict, sf: dict, tag: str) -> list:
    """Report 002's slide-task claims for one network, from the summaries of its best (``sb``) and final weights."""
    out = []
    last = sb["train_return_last_tenth"]
    cv = float(np.std(last) / abs(np.mean(last)))
    out.append(Claim("002", f"slide ({tag}): extreme variance between runs", "-",
                     f"CV of final returns {cv:.2f}", bool(cv >= 0.5), "coefficient of variation at least 0.5"))
    k = pick_slider(sb["trace_checkpoints"], sb["test_return"])  # the run with the most checkpoints
    cps = sb["trace_checkpoints"][k]
    sliding = bool(cps >= 4)
    out.append(Claim("002", f"slide ({tag}): a trained policy slides end to end", "-",
                     f"run {k}: {cps:.1f} checkpoints per test", sliding, "at least 4 per test episode"))
    r2 = sb["trace_r2"][k]
    out.append(Claim("002", f"slide ({tag}): x(t) like a harmonic oscillator", "-",
                     "no oscillation" if np.isnan(r2) else f"run {k}: sine fit R² = {r2:.2f}",
                     bool(sliding and r2 >= 0.8) if sliding else None,
                     "R² at least 0.8" if sliding else "no run slides, so there is no oscillation to fit"))
    sp, band = sb["trace_peak_speed"][k], SLIDE_SPEED_BAND
    gap = abs(sp - REPORT002["slide_speed"])
    edge = "; consistent, at the band's edge" if sliding and 0.8 * band <= gap <= band else ""
    out.append(Claim("002", f"slide ({tag}): |x_dot| near 1.5 m/s", f"~{REPORT002['slide_speed']:g}",
                     f"run {k}: {sp:.2f} m/s at x = 0, {gap:.2f} from {REPORT002['slide_speed']:g}",
                     bool(gap <= band) if sliding else None,
                     f"within {band:g} m/s{edge}" if sliding else "no run slides"))
    full = sb["trace_full_length"][k]
    out.append(Claim("002", f"slide ({tag}): 2500-step training holds for 3000", "yes",
                     f"run {k}: {100 * full:.0f} % of tests reach 3000", bool(full >= 0.9), "at least 90 %"))
    rb, rf = np.median(sb["test_return"]), np.median(sf["test_return"])
    out.append(Claim("002", f"slide ({tag}): early stopping's best weights beat the final", "-",
                     f"median test return {rb:.0f} vs {rf:.0f}", bool(rb > rf), "medians over runs"))
    return out


# --------------------------------------------------------------------- slide: phases and activations
def slide_phases(episode_returns, episode_lengths, window: int = 50) -> dict:
    """What a slide run's stored training curve can say of report 002's training phases, run by run.

    The stored curves hold each training episode's return and length, not its
    positions, so the phases can only be bounded. Without its bonus Eq. 3 pays
    at most :data:`SLIDE_STEP_MAX` a step, and at least 0 while ``|x| <= 2.2``
    (``|C_k - x| <= 4`` there). So a return above ``SLIDE_STEP_MAX`` times the
    length contains a checkpoint's bonus (``n`` checkpoints above that plus
    ``(n - 1) * SLIDE_BONUS``), and a negative return contains the -100 for
    being beyond 2.2 m. Each bound finds its event no earlier than it happened.

    Parameters
    ----------
    episode_returns, episode_lengths : array_like, shape (runs, episodes)
    window : int
        Episodes in the two length medians.

    Returns
    -------
    dict of ndarray, shape (runs,)
        ``first_checkpoint``, ``first_two``, ``first_penalty``: the first
        training episode (1-based) certain to contain a checkpoint, two
        checkpoints, a penalty (NaN: none); ``length_start``: the median length
        of the first ``window`` episodes; ``length_before``: that of the
        ``window`` episodes before ``first_checkpoint``.
    """
    returns = np.asarray(episode_returns, dtype=float)
    lengths = np.asarray(episode_lengths, dtype=float)
    if returns.shape != lengths.shape or returns.ndim != 2:
        raise ValueError(f"episode_returns and episode_lengths must have one shape (runs, episodes), got "
                         f"{returns.shape} and {lengths.shape}")

    def first(mask):
        hit = mask.any(axis=1)
        return np.where(hit, mask.argmax(axis=1) + 1.0, np.nan)

    ceiling = SLIDE_STEP_MAX * lengths
    out = {"first_checkpoint": first(returns > ceiling), "first_two": first(returns > ceiling + SLIDE_BONUS),
           "first_penalty": first(returns < 0), "length_start": np.median(lengths[:, :window], axis=1)}
    before = []
    for run, e in zip(lengths, out["first_checkpoint"]):
        end = run.size if np.isnan(e) else int(e) - 1
        before.append(np.median(run[max(0, end - window):end]) if end > 0 else np.nan)
    out["length_before"] = np.array(before)
    return out


def phase_claim(phases: dict) -> Claim:
    """Report 002's training phases of the slide task: untestable from returns and lengths; what the bounds show."""
    n = phases["first_checkpoint"].size
    grew = int(np.sum(phases["length_before"] > phases["length_start"]))
    both = np.isfinite(phases["first_checkpoint"]) & np.isfinite(phases["first_penalty"])
    return Claim("002", "slide: phases balance, go left, penalties, slide", "-",
                 f"longer episodes before a checkpoint in {grew}/{n}; "
                 f"a checkpoint and a penalty in {int(both.sum())}/{n}",
                 None, "the stored curves hold returns and lengths, not positions: the phases can only be bounded")


def silent_units(policies, n_episodes: int = 5, test_steps: int = 3000, seed: int = TEST_SEED) -> np.ndarray:
    """First-layer units of slide policies that never fire on the states they visit.

    A unit is silent when its pre-activation is at most 0 on every observation
    (state and one-hot code) of ``n_episodes`` test episodes: a ReLU unit that
    is silent there passes no gradient on them either, the report's "dying
    ReLU".

    Parameters
    ----------
    policies : sequence of PolicyNetwork
        Slide policies (6 inputs).
    n_episodes, test_steps : int
        The test episodes (sampled actions), the package's first ones.
    seed : int

    Returns
    -------
    ndarray of int, shape (len(policies),)
    """
    import torch

    policies = list(policies)
    ev = evaluate_policies(policies, n_episodes, seed, reward="slide", max_episode_steps=test_steps,
                           record_states=True)
    n_pol, n_ep, steps_1, _ = ev.states.shape
    flat = ev.states.reshape(n_pol * n_ep, steps_1, 4)
    reward = SlideReward()
    k = reward.reset(n_pol * n_ep)
    codes = [k]
    for t in range(steps_1 - 1):  # the checkpoint index of every observation, as the environment kept it
        _, k = reward.step(flat[:, t], np.zeros(k.size, dtype=int), flat[:, t + 1], k)
        codes.append(k)
    codes = np.stack(codes, axis=1).reshape(n_pol, n_ep, steps_1)
    acted = np.arange(steps_1)[None, :] < ev.lengths[:, :, None]  # the states each policy acted on
    out = []
    for p, policy in enumerate(policies):
        obs = np.c_[ev.states[p][acted[p]], reward.extras(codes[p][acted[p]])].astype(np.float32)
        with torch.no_grad():
            pre = torch.from_numpy(obs) @ policy.weights[0].T + policy.biases[0]
        out.append(int((pre.max(dim=0).values <= 0).sum()))
    return np.array(out)


def activation_claims(checkpoints: dict, silent: np.ndarray) -> tuple:
    """Sigmoid against ReLU on the slide task: claims and the intervals behind them.

    Parameters
    ----------
    checkpoints : dict
        ``weights -> (sigmoid, relu)``: checkpoints per test episode of each
        run, for ``"best"`` and ``"final"`` weights.
    silent : ndarray
        Silent first-layer units of each ReLU run's best weights (:func:`silent_units`).

    Returns
    -------
    (list of Claim, dict)
        The claims, and ``weights -> DiffCI`` of ``mean(sigmoid) - mean(relu)`` (seed 0), each at
        the level ``1 - 0.05 / len(checkpoints)``: a 5 % error rate for the comparisons together
        (Bonferroni).
    """
    out, cis = [], {}
    level = 1 - 0.05 / len(checkpoints)
    for weights, (sig, relu) in checkpoints.items():
        ci = bootstrap_diff_ci(relu, sig, seed=0, level=level)  # mean(sigmoid) - mean(relu)
        cis[weights] = ci
        verdict = True if ci.low > 0 else (False if ci.high < 0 else None)
        out.append(Claim("002", f"slide: sigmoid slides better than ReLU ({weights} weights)", "-",
                         f"checkpoints per test {np.mean(sig):.1f} vs {np.mean(relu):.1f}: "
                         f"{ci.diff:+.2f} [{ci.low:+.2f}, {ci.high:+.2f}]", verdict,
                         f"mean over runs; {100 * level:g} % bootstrap interval of the difference (seed 0; "
                         f"Bonferroni for {len(checkpoints)} comparisons)"
                         + ("; it includes 0" if verdict is None else "")))
    med = float(np.median(silent))
    out.append(Claim("002", "slide: ReLU units die", "-", f"median {med:.0f} silent first-layer units per run",
                     bool(med >= 1), "pre-activation <= 0 on every visited state; median at least 1"))
    return out, cis

# --------------------------------------------------------------------- shaping
def shaping_returns(states, lengths, terminated, c: float, gamma: float) -> dict:
    r"""Discounted returns of recorded episodes under the +1 reward, and under two shapings of it.

    With the potential :math:`\Phi(s) = -c\,|\theta|`, set to 0 at a terminal state,

    .. math::

        F_t = \gamma \Phi(s_{t+1}) - \Phi(s_t) \quad \text{(potential-based; Ng, Harada and Russell 1999)},
        \qquad
        B_t = c \max(0, |\theta_t| - |\theta_{t+1}|) \quad \text{(progress paid, regress free)}.

    A potential-based term telescopes: :math:`\sum_{t<T} \gamma^t (1 + F_t) = G - \Phi(s_0) + \gamma^T \Phi(s_T)`,
    with :math:`\Phi(s_T) = 0` when the episode terminated (``telescoped``, computed from that formula, to check).

    Parameters
    ----------
    states : array_like, shape (E, T + 1, 4)
        Each episode's states, initial first (anything after the end is ignored).
    lengths : array_like of int, shape (E,)
        Steps of each episode (its last state is ``states[e, lengths[e]]``).
    terminated : array_like of bool, shape (E,)
        Whether the episode ended in a terminal state (False: cut by the time limit).
    c : float
        The potential's scale (per rad).
    gamma : float
        The discount of the return, and of :math:`F` (they must be the same for the telescoping).

    Returns
    -------
    dict of ndarray, shape (E,)
        ``plain`` :math:`\sum_t \gamma^t`, ``potential`` :math:`\sum_t \gamma^t (1 + F_t)`,
        ``bonus`` :math:`\sum_t \gamma^t (1 + B_t)` and ``telescoped``.
    """
    s = np.asarray(states, dtype=float)
    lengths = np.asarray(lengths)
    terminated = np.asarray(terminated, dtype=bool)
    if s.ndim != 3 or s.shape[2] != 4 or lengths.shape != (s.shape[0],) or terminated.shape != lengths.shape:
        raise ValueError(f"states must have shape (E, T + 1, 4) and lengths, terminated shape (E,); got "
                         f"{s.shape}, {lengths.shape} and {terminated.shape}")
    if lengths.size and (lengths.min() < 1 or lengths.max() >= s.shape[1]):
        raise ValueError(f"lengths must be in [1, {s.shape[1] - 1}] for states of {s.shape[1]} steps, got "
                         f"{lengths.min()} to {lengths.max()}")
    E, steps = s.shape[0], s.shape[1] - 1
    t = np.arange(steps)
    live = t[None, :] < lengths[:, None]
    theta = np.abs(np.nan_to_num(s[:, :, 2]))
    last = np.arange(steps + 1)[None, :] == lengths[:, None]
    phi = np.where(last & terminated[:, None], 0.0, -c * theta)  # the potential, 0 at a terminal state
    discount = gamma ** t
    F = gamma * phi[:, 1:] - phi[:, :-1]
    B = c * np.maximum(theta[:, :-1] - theta[:, 1:], 0.0)
    plain = np.where(live, discount, 0.0).sum(axis=1)
    return {"plain": plain, "potential": np.where(live, discount * (1.0 + F), 0.0).sum(axis=1),
            "bonus": np.where(live, discount * (1.0 + B), 0.0).sum(axis=1),
            "telescoped": plain - phi[:, 0] + gamma ** lengths * phi[np.arange(E), lengths]}


#: The two discounts of the shaping comparison, and how the text names each.
SHAPING_DISCOUNTS = ((0.99, "at γ = 0.99"), (1.0, "undiscounted"))


def shaping_verdict(crossing: dict) -> tuple:
    """The shaping comparison of two fixed policies in words, written for whichever way its numbers fall.

    The policies are simulated in the chapter's build, so a CPU that rounds
    differently may change their episodes; each sentence is therefore built
    whole, its explanation included, for every outcome.

    Parameters
    ----------
    crossing : dict
        ``gamma -> {"gap", "pot", "bon", "c_pot", "c_bonus"}`` for gamma 0.99
        and 1.0: the +1 reward's difference of mean returns, quiet minus
        wobbly; how much each unit of the scale c adds to that difference
        under the potential-based hint and under the progress bonus; and the
        scale from which each reverses the order (``inf``: never).

    Returns
    -------
    (str, str)
        The verdict paragraph, and the one sentence the chapter's summary of
        the lab gives it.
    """
    missing = [g for g, _ in SHAPING_DISCOUNTS if g not in crossing]
    if missing:
        raise ValueError(f"crossing needs the discounts {[g for g, _ in SHAPING_DISCOUNTS]}, missing {missing}")
    (g99, at99), (g1, at1) = SHAPING_DISCOUNTS
    gap = {g: float(crossing[g]["gap"]) for g in crossing}
    if not (gap[g99] > 0 and gap[g1] > 0):
        return (f"Under the +1 reward the quiet policy is not the better one under both discounts: quiet minus "
                f"wobbly is {gap[g99]:+.3f} in the discounted return the agent trains on (γ = {g99:g}), and "
                f"{gap[g1]:+.2f} steps undiscounted. There is no preference for a hint to reverse, so this "
                "build's two policies cannot show what the two hints do to one.",
                "A bonus that pays for progress without charging for regress is not a difference of potentials, "
                "so it can change the task; this build's two policies cannot show it, as neither is the better "
                "one under both discounts.")
    out = [f"Under the +1 reward the quiet policy is the better one: the difference is {gap[g99]:.3f} in the "
           f"discounted return the agent trains on (γ = {g99:g}), and {gap[g1]:.2f} steps undiscounted."]
    c_pot = {g: float(crossing[g]["c_pot"]) for g in crossing}
    if all(np.isinf(c) for c in c_pot.values()):  # the leftover never pushes towards the wobbly policy
        moves = ("moves the difference towards the quiet policy" if crossing[g99]["pot"] > 0 else
                 "does not move the difference at all")
        out.append(f"The potential-based hint never reverses that order, for any positive c, {at99} or {at1}: "
                   f"here the time limit's leftover {moves}.")
    else:
        words = {g: "never reverses it" if np.isinf(c_pot[g]) else f"reverses it only from c = {c_pot[g]:.3g} per rad"
                 for g in c_pot}
        out.append(f"The potential-based hint {words[g99]} {at99}, and {words[g1]} {at1}: where it reverses the "
                   "order, the time limit's leftover has moved the difference towards the wobbly policy.")
    c_bonus = {g: float(crossing[g]["c_bonus"]) for g in crossing}
    hack = "That is reward hacking in its plainest form: the agent collects the hint and neglects the task."
    if np.isfinite(c_bonus[g99]) and np.isfinite(c_bonus[g1]):
        out.append(f"The progress bonus reverses the order from c = {c_bonus[g99]:.2f} per rad {at99} "
                   f"({c_bonus[g1]:.2f} {at1}). Above that scale, an agent that maximises the shaped return "
                   f"prefers the wobbly policy to the quiet one. {hack}")
    elif np.isfinite(c_bonus[g99]) or np.isfinite(c_bonus[g1]):
        g, at, other = (g99, at99, at1) if np.isfinite(c_bonus[g99]) else (g1, at1, at99)
        out.append(f"The progress bonus reverses the order from c = {c_bonus[g]:.2f} per rad {at}, and for no c "
                   f"{other}. Above that scale, an agent that maximises the return shaped {at} prefers the wobbly "
                   f"policy to the quiet one. {hack}")
    else:
        out.append("The progress bonus does not reverse the order either, for any positive c: on these two "
                   "policies wobbling does not earn enough of it to make up for the falls. It can still be "
                   "farmed in principle, since it is not a difference of potentials.")
    if np.isfinite(c_bonus[g99]):
        summary = (f"A bonus that pays for progress without charging for regress can be farmed: from c = "
                   f"{c_bonus[g99]:.2f} per rad it ranks a wobbling pole above a quiet one.")
    else:
        summary = ("A bonus that pays for progress without charging for regress is not a difference of "
                   "potentials and can be farmed in principle, although on our two policies it reverses their "
                   f"order for no c in the return the agent trains on (γ = {g99:g}).")
    return " ".join(out), summary


# --------------------------------------------------------------------- tables
def per_run_table(columns: dict, rows) -> str:
    """One line per quantity, one column per study label, each cell every run's value.

    Parameters
    ----------
    columns : dict
        Column title -> a summary (``as_arrays`` of a study's metrics).
    rows : sequence of (key, label, fmt)
        The summary's key, the line's label and a format for one value (``"{:.0f}"``).
    """
    width = 52
    lines = [f"{'':26s}" + "".join(f"{title:>{width}s}" for title in columns)]
    for key, label, fmt in rows:
        cells = [" ".join(fmt.format(v) for v in np.ravel(summary[key])) for summary in columns.values()]
        lines.append(f"{label:26s}" + "".join(f"{c:>{width}s}" for c in cells))
    return "\n".join(lines)


def oscillation_table(summaries: dict) -> str:
    """Report 001's Table 1 (top speed, mean test length) beside the median and range over our runs.

    ``summaries`` maps ``"oscillation"`` and ``"oscillation_v2"`` to their summaries.
    """
    lines = [f"{'':16s}{'max speed (m/s)':>36s}{'mean test length (of 1000)':>40s}",
             f"{'':16s}{'report':>12s}{'ours: median [range]':>24s}{'report':>14s}{'ours: median [range]':>26s}"]
    for name, label in (("oscillation", "Algorithm 2"), ("oscillation_v2", "v2")):
        s, n = np.asarray(summaries[name]["max_speed"]), np.asarray(summaries[name]["test_length"])
        lines.append(f"{label:16s}{REPORT001_TABLE1[name][0]:12.2f}{np.median(s):10.2f} [{s.min():.2f}, {s.max():.2f}]"
                     f"{REPORT001_TABLE1[name][1]:14.1f}{np.median(n):10.0f} [{n.min():.0f}, {n.max():.0f}]")
    return "\n".join(lines)


def slide_table(summaries: dict, best_episodes: dict) -> str:
    """Each slide run's best and final weights: test length, checkpoints per episode, sine fit.

    Parameters
    ----------
    summaries : dict
        Study name -> {"best": summary, "final": summary}.
    best_episodes : dict
        Study name -> each run's best training episode, shape (runs,).
    """
    lines = [f"{'':18s}{'run':>4s}{'best episode':>14s}{'weights':>9s}{'test length':>13s}"
             f"{'checkpoints/episode':>21s}{'sine fit R²':>13s}{'period (s)':>12s}"]
    for name, by_weights in summaries.items():
        sb, sf = by_weights["best"], by_weights["final"]
        for k in range(len(np.ravel(sb["test_length"]))):
            for w, s in (("best", sb), ("final", sf)):
                best_ep = best_episodes[name][k] if w == "best" else ""
                lines.append(f"{name if k == 0 and w == 'best' else '':18s}{k:4d}{best_ep:>14}{w:>9s}"
                             f"{s['test_length'][k]:13.0f}{s['trace_checkpoints'][k]:21.1f}"
                             f"{s['trace_r2'][k]:13.2f}{s['trace_period'][k]:12.1f}")
    return "\n".join(lines)


# --------------------------------------------------------------------- plots
def plot_run_histograms(ax, histograms, target=None, band=0.05):
    """Each run's distribution of cart positions (runs, 96 counts in ``X_BINS``); ``target`` ± ``band`` shaded."""
    for k, counts in enumerate(np.asarray(histograms)):
        ax.stairs(counts / (counts.sum() * np.diff(X_BINS)), X_BINS, label=f"run {k}")
    if target is not None:
        ax.axvspan(target - band, target + band, color="k", alpha=0.15, lw=0)
    ax.set_xlabel("cart position x (m), every test step")
    ax.set_ylabel("density")
    ax.legend(fontsize=7, ncol=2)

def plot_band(ax, curves, window: int = LEARN_WINDOW, **kw):
    """Mean ± std over runs of training curves (runs, episodes), as a moving average of ``window`` episodes."""
    mean, std = mean_std_band(np.asarray(curves, dtype=float), window)
    e = np.arange(1, mean.size + 1)
    line, = ax.plot(e, mean, **kw)
    ax.fill_between(e, mean - std, mean + std, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("training episode")
    return line


def plot_runs(ax, curves, window: int = 20, **kw):
    """Every run's training curve (moving average), one line each: the variance between trainings."""
    for c in moving_average(np.asarray(curves, dtype=float), window):
        ax.plot(np.arange(1, c.size + 1), c, lw=1, **kw)
    ax.set_xlabel("training episode")


def plot_histograms(ax, histograms, label=None, **kw):
    """The pooled distribution of cart positions from per-run counts in ``X_BINS`` (runs, 96)."""
    counts = np.asarray(histograms).sum(axis=0)
    width = np.diff(X_BINS)
    ax.stairs(counts / (counts.sum() * width), X_BINS, fill=True, alpha=0.55, label=label, **kw)
    ax.set_xlabel("cart position x (m), every test step")
    ax.set_ylabel("density")


def plot_trace(ax, states, dt, checkpoints=None, seconds=None, **kw):
    """x(t) of one episode's states (T + 1, 4); dotted lines at the slide task's checkpoints."""
    states = np.asarray(states)
    n = states.shape[0] if seconds is None else min(states.shape[0], int(round(seconds / dt)) + 1)
    ax.plot(dt * np.arange(n), states[:n, 0], **kw)
    for c in (() if checkpoints is None else np.ravel(checkpoints)):
        ax.axhline(c, color="k", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("x (m)")
    return n
