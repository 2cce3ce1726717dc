"""Support for the actor-critic chapter: the blog's plots as bands over seeds, its claims, the ablation.

The chapter reads the stored studies of :mod:`cartpole_course.studies.actor_critic`
and :mod:`cartpole_course.studies.policy_gradient`; this module turns them
into figures and tables, every verdict computed (:class:`~cartpole_course.chapters.claims.Claim`).
"""

from __future__ import annotations

import numpy as np

from ..._validate import integer
from ...rl.stats import bootstrap_diff_ci, mean_std, paired_bootstrap_diff_ci
from .claims import Claim

__all__ = ["BLOG_PANELS", "CHOICES", "R_MAX", "ablation_rows", "action_concentration", "best_lambda_words",
           "blog_claims", "discounted_bound", "plot_bands", "ppo_words", "report004_claims", "stuck_from",
           "variance_ratio_ci"]

#: The largest reward of one step of the blog's task: 4.8²/100 + 2.
R_MAX = 4.8 ** 2 / 100 + 2.0

#: The blog's plots: (per-epoch field, y label, log scale).
BLOG_PANELS = (
    ("mean_depth", "depth reached", False),
    ("mean_reward_to_go", "mean reward-to-go", False),
    ("policy_grad_norm", "policy gradient norm", True),
    ("value_grad_norm", "value gradient norm", True),
    ("advantage_mean", "advantage mean", False),
    ("advantage_std", "advantage std", True),
)

#: What the blog does not give, what we chose, and why: (choice, ours, reason).
CHOICES = (
    ("force F of the three actions", "10 N (-F, 0, +F)",
     "the blog uses 'cart pole with discrete actions, as it was originally presented' and gives no F; we take "
     "Barto, Sutton and Anderson's 10 N (Gymnasium's force_mag); checked against 5 N and 20 N below"),
    ("initial state", "each component uniform in [-0.05, 0.05]",
     "Gymnasium's start; the blog says nothing; checked against ±0.2 and a pole anywhere below"),
    ("pole length", "ℓ = 1 m (CartPoleParams.blog())",
     "our inference (the blog never states ℓ): its linearisation example matches Gymnasium's equations "
     "with ℓ = 1.0"),
    ("reward at which state", "the state after the step",
     "the course's convention; then 'zero when |x| is out of bounds' pays 0 on the step that leaves"),
    ("learning rates", "Adam 1e-3 for both networks",
     "Flux's default Adam step, which the blog's Julia code most likely kept"),
    ("optimiser with Adam off (vanilla)", "plain gradient descent, step 1e-3",
     "our assumption: the blog names Adam once, among its design decisions ('Which optimizer to use (I used "
     "Adam).'), never as a fix, and does not say what its vanilla run used; so we run vanilla both ways"),
    ("Huber δ", "1.0", "Flux's default for huber_loss"),
    ("clamp of the standardised reward-to-go", "±5", "the blog's max_standardized_r_togo is not given; 5 σ "
     "clips only outliers"),
    ("element-wise gradient clamp", "±1", "the blog's max_gradient is not given; 1 binds on the critic's "
     "gradient (elements of order 10-100 at the start), hardly on the policy's (order 0.1)"),
    ("L2 weights w_reg", "0.01 for both networks", "not given; small against the gradients, a tie-breaker "
     "as the blog describes it"),
    ("running statistics", "equal weights over all epochs, this epoch included before standardising",
     "OnlineStats' Mean and Variance weigh equally; folding the epoch in first avoids dividing by σ = 0 in "
     "the first epoch, and lets one epoch be standardised at once"),
    ("weight initialisation", "torch.nn.Linear's U(±1/√fan_in) for weights and biases",
     "the course's init_layer; Flux's Dense would draw Glorot-uniform weights and zero biases"),
    ("advantage", "A = r_togo - U(s)", "what the blog's code computes; its text's r + γU(s') - U(s) is "
     "the option advantage='td'"),
    ("gradient norms plotted", "before clamping and L2", "the estimator's own size, what the blog's "
     "run_epoch computes"),
    ("test of a trained policy", "the package's test episodes at the study's depth, actions sampled",
     "the course's one evaluator on its test episodes; 'balanced' = the cart stays on the track and the "
     "pole never falls below the horizontal"),
)


def discounted_bound(r: float, gamma: float, steps: int) -> float:
    r"""The largest value :math:`\sum_{k=1}^{n} r \gamma^{k-1} = r (1 - \gamma^n) / (1 - \gamma)`."""
    return r * (1.0 - gamma ** steps) / (1.0 - gamma)


def best_lambda_words(best: dict) -> str:
    """Which λ of the GAE table is best for each number N of averaged samples, as a whole sentence.

    The table is estimated from random episodes in the chapter's build, so
    the sentence is written for either outcome: the best λ growing with N,
    as the bias-variance trade-off predicts, or not.

    Parameters
    ----------
    best : dict
        N -> the λ with the smallest bias² + variance / N, for increasing N (at least two).
    """
    if len(best) < 2:
        raise ValueError(f"best_lambda_words needs the best λ for at least two values of N, got {best!r}")
    ns = list(best)
    if any(a >= b for a, b in zip(ns, ns[1:])):
        raise ValueError(f"best_lambda_words: the values of N must increase, got {ns}")
    listed = ", ".join(f"{best[n]:g} for N = {n}" for n in ns[:-1]) + f" and {best[ns[-1]]:g} for N = {ns[-1]}"
    lams = [best[n] for n in ns]
    if all(a <= b for a, b in zip(lams, lams[1:])):
        return (f"Of the values of λ in the table, the best is {listed}: the more samples an update averages, "
                "the larger the λ it can afford.")
    return (f"Of the values of λ in the table, the best is {listed}. In this build the best λ does not grow "
            "steadily with N: the bias² estimates carry a standard error (in the table) that can reorder two "
            "values of λ whose errors are close.")


def ppo_words(kl_clip: float, kl_plain: float, clip_percent: float, entropy_clip: float,
              entropy_plain: float) -> dict:
    """The PPO demonstration's three comparisons, each a whole sentence for whichever way it falls.

    The runs train in the chapter's build, and another CPU may train them
    differently, so no sentence assumes its outcome.

    Parameters
    ----------
    kl_clip, kl_plain : float
        Median KL(old ‖ new) per iteration with the clip and without it.
    clip_percent : float
        Median share (%) of a batch whose ratio lies outside 1 ± ε after the clipped update.
    entropy_clip, entropy_plain : float
        The policy's entropy (nats) at the last iteration, with the clip and without it.

    Returns
    -------
    dict
        ``"kl"``, ``"clip"`` and ``"entropy"``: one or two sentences each.
    """
    if kl_plain > kl_clip:
        kl = f"That is {kl_plain / kl_clip:.2g} times as far."
    else:
        kl = "In these runs the clip did not make the steps smaller."
    if clip_percent > 0:
        clip = (f"The clip did not stop every ratio at its edge: after an update a median {clip_percent:.0f} % of "
                "the batch lies outside 1 ± ε, carried there by the steps taken for other samples or by one step "
                'that overshot, which is what "not enforced" means above.')
    else:
        clip = ("After an update the median share of the batch outside 1 ± ε is 0: in these runs the clip held "
                "every ratio, although nothing enforces it (a step taken for one sample moves the shared weights, "
                "and so the other samples' ratios).")
    if entropy_plain < entropy_clip:
        entropy = (f"The larger steps also make the policy sure of its actions sooner: at the last iteration its "
                   f"entropy is {entropy_plain:.2f} nats without the clip and {entropy_clip:.2f} with it "
                   "(log 2 ≈ 0.69 for a coin), a step towards the collapse onto one action that the report-004 "
                   "section below describes.")
    else:
        entropy = (f"At the last iteration the policy's entropy is {entropy_plain:.2f} nats without the clip and "
                   f"{entropy_clip:.2f} with it (log 2 ≈ 0.69 for a coin): in these runs the larger steps did "
                   "not make the unclipped policy surer of its actions.")
    return {"kl": kl, "clip": clip, "entropy": entropy}


def plot_bands(ax, curves, label=None, log=False, color=None):
    """Mean ± one standard deviation over seeds of per-epoch curves, shape (S, epochs) (log: of log10)."""
    x = np.arange(1, curves.shape[1] + 1)
    data = np.log10(curves) if log else curves
    mean, std = mean_std(data, axis=0)
    line, = ax.plot(x, 10 ** mean if log else mean, label=label, color=color, lw=1.2)
    lo, hi = (10 ** (mean - std), 10 ** (mean + std)) if log else (mean - std, mean + std)
    ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.25, lw=0)
    if log:
        ax.set_yscale("log")
    return line


def _fmt(x, digits=3):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def blog_claims(runs, depth: int, window: int = 20, gamma: float = 0.995) -> list:
    """The blog's claims beside the stored runs: ``runs`` maps configuration -> stored_runs(...) dicts.

    Needs ``vanilla``, ``vanilla_adam`` and ``stabilised`` (``ac_blog``) and, for
    the advantage claim, ``no_standardize`` (``ac_ablation``) when present.
    ``depth`` is the stored runs' maximum depth (the blog's is 1000), ``window``
    the number of last epochs a "settles near" claim is read on.
    """
    van, vad, stab = runs["vanilla"], runs["vanilla_adam"], runs["stabilised"]
    claims = []
    bal = {k: float(runs[k]["test"]["balanced"].mean()) for k in ("vanilla", "vanilla_adam", "stabilised")}
    ret = {k: runs[k]["test"]["returns"].mean(axis=1) for k in ("vanilla", "vanilla_adam", "stabilised")}
    ci = bootstrap_diff_ci(ret["vanilla_adam"], ret["stabilised"], seed=0)
    claims.append(Claim("blog", "vanilla actor-critic fails (does not balance)", "'isn't doing too well'",
                        f"balanced in {100 * bal['vanilla']:.0f} % (plain GD) / {100 * bal['vanilla_adam']:.0f} % "
                        f"(Adam) of test episodes",
                        max(bal["vanilla"], bal["vanilla_adam"]) <= 0.2 and ci.low > 0,
                        "agrees if both vanilla runs balance in at most 20 % of test episodes and stabilised "
                        "scores higher than vanilla with Adam (95 % CI of the test return)"))
    ratio = np.nanmedian(vad["curves"]["value_grad_norm"] / vad["curves"]["policy_grad_norm"])
    claims.append(Claim("blog", "the value gradient's norm is 'massive'", "'massive'",
                        f"median value/policy norm ratio {ratio:.0f} (vanilla, Adam)", bool(ratio >= 100),
                        "agrees if the value gradient is at least 100 times the policy's"))
    b2000, b_ours = discounted_bound(R_MAX, gamma, 2000), discounted_bound(R_MAX, gamma, depth)
    top = float(np.nanmax(stab["curves"]["start_reward_to_go"]))
    claims.append(Claim("blog", "U(s) can reach ≈ 446 (2.23 a step over 2000 steps, γ = 0.995)", "446",
                        f"{b2000:.1f} over 2000 steps; {discounted_bound(R_MAX, gamma, 1000):.1f} over the blog's "
                        f"depth 1000; {b_ours:.1f} over our depth {depth}, largest mean start value seen {top:.0f}",
                        bool(abs(b2000 - 446) < 1 and top <= b_ours),
                        "agrees if the sum is 446 within 1 and no stored start value exceeds the bound"))
    closest = runs.get("no_standardize", vad)
    name = "no_standardize" if "no_standardize" in runs else "vanilla_adam"
    w = slice(-window, None)
    a0, s0 = float(np.mean(closest["curves"]["advantage_mean"][:, 0])), float(np.mean(
        closest["curves"]["advantage_std"][:, 0]))
    a1, s1 = float(np.nanmean(closest["curves"]["advantage_mean"][:, w])), float(np.nanmean(
        closest["curves"]["advantage_std"][:, w]))
    where = "" if depth == 1000 else f"; our depth is {depth}, not 1000, so rewards-to-go are smaller"
    claims.append(Claim("blog", "before standardising, the advantage starts near 150 ± 50", "150 ± 50",
                        f"{a0:.0f} ± {s0:.0f} (epoch 1, {name})", bool(100 <= a0 <= 225 and 33 <= s0 <= 75),
                        "agrees if mean and std are within a factor 1.5 of the blog's" + where))
    claims.append(Claim("blog", "... and settles near 0 ± 30", "0 ± 30",
                        f"{a1:.1f} ± {s1:.1f} (last {window} epochs)", bool(abs(a1) <= 10 and 15 <= s1 <= 60),
                        "agrees if |mean| ≤ 10 and the std is within a factor 2 of 30" + where))
    sa = float(np.nanmean(stab["curves"]["advantage_std"][:, w]))
    sm = float(np.nanmean(stab["curves"]["advantage_mean"][:, w]))
    claims.append(Claim("blog", "stabilised: the advantage is kept roughly standardised", "≈ 0 ± 1",
                        f"{sm:.2f} ± {sa:.2f} (last {window} epochs)", bool(abs(sm) <= 0.5 and 0.3 <= sa <= 2.0),
                        "agrees if |mean| ≤ 0.5 and the std is in [0.3, 2]"))
    epochs = stab["curves"]["mean_depth"].shape[1]
    depth_mean = stab["curves"]["mean_depth"].mean(axis=0)
    hit = np.flatnonzero(depth_mean >= 0.99 * depth)
    first = int(hit[0]) + 1 if hit.size else None
    claims.append(Claim("blog", "stabilised: the policy quickly learns to stay within bounds", "'pretty quickly'",
                        f"mean depth ≥ {0.99 * depth:.0f} from epoch {first} of {epochs}" if first
                        else f"mean depth never ≥ {0.99 * depth:.0f} in {epochs} epochs (best {depth_mean.max():.0f})",
                        bool(first is not None and first <= max(epochs // 5, 1)),
                        "agrees if within the first fifth of the epochs"))
    # "We can see that we have more-or-less converged": the stabilised run's mean reward-to-go, last 50
    # epochs against the 50 before, per seed (a paired difference within 5 % of the level, by its 95 % CI)
    rtg = stab["curves"]["mean_reward_to_go"]
    if rtg.shape[1] >= 100:
        before, last = np.nanmean(rtg[:, -100:-50], axis=1), np.nanmean(rtg[:, -50:], axis=1)
        dci = paired_bootstrap_diff_ci(before, last, seed=0)  # the same seed twice: paired
        tol = 0.05 * abs(float(before.mean()))
        conv = True if max(abs(dci.low), abs(dci.high)) <= tol else False if (dci.low > tol or dci.high < -tol) else None
        claims.append(Claim("blog", "stabilised: the mean reward-to-go has 'more-or-less converged'", "'converged'",
                            f"last 50 epochs {last.mean():.1f} against the 50 before {before.mean():.1f}: change "
                            f"{dci.diff:+.2f}, 95 % CI [{dci.low:+.2f}, {dci.high:+.2f}] (5 % of the level: "
                            f"{tol:.2f})", conv,
                            "agrees if the whole CI of the change lies within 5 % of the level, disagrees if it lies "
                            "outside; cannot tell otherwise"))
    # "This leads to large instabilities, particularly late in training" (the vanilla run's value gradient), under
    # both readings of the blog's vanilla optimiser; a seed whose weights became NaN has diverged (counted apart)
    if van["curves"]["value_grad_norm"].shape[1] >= 200:
        parts, verdicts = [], []
        for label, run in (("plain GD", van), ("Adam", vad)):
            vg = run["curves"]["value_grad_norm"]
            dead = ~np.isfinite(vg).all(axis=1)
            ok = ~dead
            part = f"{label}: "
            if ok.sum() >= 2:
                logs = np.log(np.median(vg[ok, -100:], axis=1) / np.median(vg[ok, :100], axis=1))
                r = variance_ratio_ci(logs)
                verdicts.append(True if r["low"] > 1 else False if r["high"] < 1 else None)
                part += f"× {r['ratio']:.2g} (95 % CI {r['low']:.2g}-{r['high']:.2g}, {r['n']} seeds)"
            else:
                verdicts.append(None)
                part += "too few finite seeds"
            if dead.any():
                first = [int(np.flatnonzero(~np.isfinite(row))[0]) + 1 for row in vg[dead]]
                part += f"; {int(dead.sum())} seeds diverged (NaN) from epoch {min(first)}"
            parts.append(part)
        late = True if all(v is True for v in verdicts) else False if all(v is False for v in verdicts) else None
        claims.append(Claim("blog", "vanilla: the value gradient's instabilities are worst late in training",
                            "'particularly late'", "median norm, last 100 epochs / first 100: " + "; ".join(parts),
                            late, "agrees if, under both readings of the vanilla optimiser, the whole CI of the "
                            "late/early ratio is above 1; disagrees if below under both; cannot tell otherwise"))
    per_step = float(ret["stabilised"].mean() / depth)
    claims.append(Claim("blog", "stabilised balances, not perfectly", "'stabilize'; 'isn't perfect'",
                        f"balanced in {100 * bal['stabilised']:.0f} % of test episodes; {per_step:.2f} of "
                        f"{R_MAX:.2f} a step", bool(bal["stabilised"] >= 0.5 and per_step < 0.99 * R_MAX),
                        "agrees if balanced in at least half the test episodes, and below the best reward a step"))
    return claims


def ablation_rows(full, ablated: dict, metric: str = "returns", seed: int = 0) -> list:
    """One row per removed fix: mean test score, difference from the full configuration, 95 % bootstrap CI.

    ``full`` and the values of ``ablated`` are stored_runs(...) dicts; the score of
    a seed is its mean test ``metric`` (``returns`` or ``balanced``).
    """
    base = full["test"][metric].astype(np.float64).mean(axis=1)
    rows = []
    for name, runs in ablated.items():
        scores = runs["test"][metric].astype(np.float64).mean(axis=1)
        ci = bootstrap_diff_ci(base, scores, seed=seed)
        rows.append({"removed": name.removeprefix("no_"), "mean": float(scores.mean()), "full": float(base.mean()),
                     "diff": ci.diff, "low": ci.low, "high": ci.high, "verdict": ci.verdict})
    return rows


def variance_ratio_ci(log_ratios, n_boot=10_000, seed=0) -> dict:
    """Geometric mean of the variance ratios (baseline / plain) over seeds, with a 95 % bootstrap CI."""
    x = np.asarray(log_ratios, dtype=np.float64)
    x = x[np.isfinite(x)]
    rng = np.random.default_rng(seed)
    boots = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.quantile(boots, [0.025, 0.975])
    return {"ratio": float(np.exp(x.mean())), "low": float(np.exp(lo)), "high": float(np.exp(hi)), "n": int(x.size)}


def report004_claims(cart: dict, episodes: int, n_seeds: int, variance: dict | None = None,
                     acrobot: dict | None = None, width: dict | None = None) -> list:
    """Report 004's numbers beside the stored metrics of ``pg_cartpole``, ``pg_acrobot`` and ``pg_width``.

    ``cart`` is ``pg_cartpole``'s ``summary["metrics"]`` and ``episodes`` its
    training episodes: a claim read at a later episode cannot be tested
    (``agrees`` None). ``acrobot`` and ``width`` are ``{"metrics": ...,
    "episodes": int}`` of those studies, or None (their claims are then listed
    as not tested). Every curve is the running average over seeds
    (:func:`cartpole_course.studies.policy_gradient.summarise_curve`).
    """
    ac, rb = cart["actor-critic"], cart["REINFORCE with baseline"]
    short = f"not testable: the stored runs have {episodes} episodes"
    c = []

    def at(entry, ep):
        return entry.get(f"mean_at_{ep}")

    def reach(entry, thr):
        return entry.get(f"mean_reaches_{thr:g}")

    def seeds_reaching(entry, thr):
        per_seed = entry.get(f"seeds_reaching_{thr:g}")
        if not per_seed:
            return ""
        return f"; {sum(r is not None for r in per_seed)} of {len(per_seed)} seeds reach it"

    v = at(ac, 150)
    c.append(Claim("004", "CartPole, actor-critic: ≈ 475 by episode 150", "475",
                   f"{v:.0f} (mean of {n_seeds} seeds)" if v is not None else f"peak {ac['peak']:.0f} in {episodes}",
                   bool(v >= 0.9 * 475) if v is not None else None,
                   "agrees if within 10 % of 475 or above" if v is not None else short))
    # (agent, its metrics, the report's episodes, the last of them, the latest episode that still agrees)
    for name, entry, theirs, last, lim in (("actor-critic", ac, "260-280", 280, 320),
                                           ("REINFORCE with baseline", rb, "150", 150, 180)):
        r = reach(entry, 495)
        if r is not None:
            c.append(Claim("004", f"CartPole, {name}: 500 by episode {theirs}", theirs, f"reaches 495 at episode {r}",
                           r <= lim, f"agrees if by episode {lim}"))
        else:
            c.append(Claim("004", f"CartPole, {name}: 500 by episode {theirs}", theirs,
                           f"peak {entry['peak']:.0f} in {episodes} episodes" + seeds_reaching(entry, 495),
                           False if episodes >= last else None,
                           f"never reaches 495 in {episodes} episodes" if episodes >= last else short))
    not_run = "not tested: the study is not stored"
    for name, theirs in (("actor-critic", 120), ("REINFORCE with baseline", 95)):
        claim = f"Acrobot, {name}: -100 within ≈ {theirs} episodes"
        lim = round(1.25 * theirs)
        if acrobot is None:
            c.append(Claim("004", claim, f"≈ {theirs}", "not run", None, not_run))
            continue
        entry, n_ep = acrobot["metrics"][name], acrobot["episodes"]
        r = reach(entry, -100)
        if r is not None:
            c.append(Claim("004", claim, f"≈ {theirs}", f"reaches -100 at episode {r}", r <= lim,
                           f"agrees if by episode {lim}"))
        else:
            c.append(Claim("004", claim, f"≈ {theirs}",
                           f"peak {entry['peak']:.0f} (episode {entry['peak_episode']}) in {n_ep} episodes"
                           + seeds_reaching(entry, -100),
                           False if n_ep >= lim else None,
                           f"never reaches -100 by episode {lim}" if n_ep >= lim else
                           f"not testable: the stored runs have {n_ep} episodes"))
    claim = "width 10: peak ≈ 140 (near episode 300); width 20: peak ≈ 250 within 350 episodes"
    if width is None:
        c.append(Claim("004", claim, "140 / 250", "not run", None, not_run))
    else:
        m = width["metrics"]
        narrow, wide = m["actor-critic, 10 units"], m["actor-critic, 20 units"]
        ok = bool(abs(narrow["peak"] - 140) <= 0.25 * 140 and abs(wide["peak"] - 250) <= 0.25 * 250)
        c.append(Claim("004", claim, "140 / 250",
                       f"{narrow['peak']:.0f} (episode {narrow['peak_episode']}) / "
                       f"{wide['peak']:.0f} (episode {wide['peak_episode']}) in {width['episodes']} episodes",
                       ok, "agrees if both peaks are within 25 % of the report's"))
    if variance is not None:
        c.append(Claim("S&B 13.4", "a learned baseline lowers the variance of the policy gradient", "lower",
                       f"variance × {variance['ratio']:.2f} (95 % CI {variance['low']:.2f}-{variance['high']:.2f}, "
                       f"{variance['n']} checkpoints)", bool(variance["high"] < 1.0),
                       "agrees if the whole CI of the ratio is below 1"))
    return c


def action_concentration(policies, env_id: str, n_episodes: int = 5) -> dict:
    """How close each policy is to always choosing one action, on the states it visits.

    Plays ``n_episodes`` test episodes of ``env_id`` per policy with the one
    evaluator (sampled actions) and returns per-policy arrays: ``max_prob``,
    the mean over visited states of max_a π(a|s) (1 for a policy that has
    collapsed onto one action, 1/n_actions for a uniform one), and
    ``action``, the action that is most often the most probable.
    """
    import torch

    from ...rl import TEST_SEED, evaluate_policies

    policies = list(policies)
    if not policies:
        raise ValueError("action_concentration: policies is empty")
    n_episodes = integer(n_episodes, "action_concentration: n_episodes", 1)
    run = evaluate_policies(policies, n_episodes, TEST_SEED, env_id=env_id, record_states=True)
    max_prob, action = np.zeros(len(policies)), np.zeros(len(policies), dtype=np.int64)
    for i, policy in enumerate(policies):
        states = run.states[i].reshape(-1, run.states.shape[-1])
        states = states[~np.isnan(states).any(axis=1)]
        with torch.no_grad():
            probs = policy.probabilities(torch.as_tensor(states, dtype=torch.float32)).numpy()
        max_prob[i] = probs.max(axis=1).mean()
        action[i] = np.bincount(probs.argmax(axis=1), minlength=probs.shape[1]).argmax()
    return {"max_prob": max_prob, "action": action}


def stuck_from(curve, level: float):
    """First episode (1-based) from which ``curve`` stays below ``level`` to the end, or None.

    None if the curve ends at or above ``level``; 1 if it is below it throughout.
    """
    curve = np.asarray(curve, dtype=np.float64)
    if curve.ndim != 1 or curve.size == 0:
        raise ValueError(f"stuck_from: curve must be a non-empty 1-D sequence, got shape {curve.shape}")
    if not np.isfinite(level):
        raise ValueError(f"stuck_from: level must be a finite number, got {level!r}")
    above = np.flatnonzero(curve >= level)
    if above.size and above[-1] == len(curve) - 1:
        return None
    return int(above[-1]) + 2 if above.size else 1
