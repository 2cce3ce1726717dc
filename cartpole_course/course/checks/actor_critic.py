"""Checkers for the exercises of chapter 10, "Actor-critic".

Each checker calls the student's function through
:func:`~cartpole_course.checks._core.call_student`, compares the answer with
the package (:func:`cartpole_course.rl.reward_to_go`,
:func:`cartpole_course.rl.actor_critic.actor_loss`,
:class:`cartpole_course.rl.DepthStats`) or with the exercise's specification on
fixed, seeded inputs, and either prints ``✓ Exercise 9.N passed.`` or raises
:class:`CheckFailed` with what was expected, what came back and a hint.
"""

from __future__ import annotations

import math

import numpy as np

from ._block import answers
from ._core import CheckFailed, call_student, compare_arrays, passed
from ._first import judge_first

__all__ = ["rollout_advantages", "standardize_epoch", "read_gradient_plot", "turn_proof_features",
           "switch_prediction"]


def _then(remark: str, hint: str) -> str:
    return f"{remark} {hint[:1].upper()}{hint[1:]}"


def _matches(got, candidate, rtol=1e-6) -> bool:
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    return g.shape == np.shape(candidate) and np.allclose(g, candidate, rtol=rtol, atol=1e-9)


# -------------------------------------------------------------------- 10.1
def _rollouts():
    rng = np.random.default_rng(101)
    cases = [(np.array([2.0, 1.0, 0.5]), np.array([1.0, 2.0, 0.0]), 0.5)]
    for T, gamma in ((8, 0.9), (40, 0.995), (1, 0.99)):
        cases.append((rng.uniform(0.0, 2.23, T), rng.normal(50.0, 20.0, T), gamma))
    return [(r, v, np.log(rng.dirichlet(np.ones(3), size=r.size)[:, 0]), g) for r, v, g in cases]


@answers("cartpole_course.rl.reinforce.reward_to_go", "cartpole_course.rl.actor_critic.actor_loss",
         "cartpole_course.rl.sarsa.nstep_return",  # r_togo[d] is the n-step return of the rest of the rollout
         "cartpole_course.rl.advantage.gae",  # with lam = 1 it is r_togo - U(s), the advantage itself
         "cartpole_course.rl.advantage.nstep_advantage",
         libraries={"scipy.signal.lfilter": "this exercise asks you to write the backward recursion yourself"})
def rollout_advantages(fn) -> None:
    """Check ``fn(rewards, values, log_probs, gamma) -> (advantages, loss)`` for one rollout (m = 1)."""
    from ...rl import reward_to_go

    ex = "10.1"
    hint = ("r_togo[d] = rewards[d] + gamma * r_togo[d + 1] (0 after the last step), A[d] = r_togo[d] - "
            "values[d], and the loss is -sum over d of A[d] * gamma**d * log_probs[d] with d counted from 0 "
            "(the blog's gamma^(k-1) with k from 1).")
    for rewards, values, log_probs, gamma in _rollouts():
        got = call_student(fn, rewards.copy(), values.copy(), log_probs.copy(), gamma, exercise=ex)
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise CheckFailed(f"Exercise {ex}: return a pair (advantages, loss), got {type(got).__name__}. "
                              f"Hint: {hint}")
        adv, loss = got
        T = rewards.size
        where = f"for a rollout of {T} step{'s' if T > 1 else ''} with gamma = {gamma}"
        r_togo = reward_to_go(rewards, gamma)
        expected_adv = r_togo - values
        d = np.arange(T)
        this_hint = hint
        td = rewards + gamma * np.append(values[1:], 0.0) - values
        for wrong, remark in ((values - r_togo, "your advantage has the wrong sign: it is r_togo - U(s)."),
                              (r_togo, "you forgot to subtract the critic's value U(s)."),
                              (td, "that is the one-step TD advantage r + gamma U(s') - U(s) of the blog's "
                                   "text; the blog's code (and this exercise) uses r_togo - U(s)."),
                              (np.cumsum(rewards * gamma ** d) - values,
                               "you summed the rewards from the start; the reward-to-go sums from d to the end.")):
            if not _matches(adv, expected_adv) and _matches(adv, wrong):
                this_hint = _then(remark, hint)
                break
        compare_arrays(adv, expected_adv, exercise=ex, what=f"the advantages {where}", hint=this_hint, rtol=1e-6)
        expected_loss = -np.sum(expected_adv * gamma ** d * log_probs)
        this_hint = hint
        for wrong, remark in ((-expected_loss, "your loss has the wrong sign: the optimiser minimises, so the "
                                               "loss is minus the objective."),
                              (-np.sum(expected_adv * log_probs), "you left out the discount gamma**d."),
                              (-np.sum(expected_adv * gamma ** (d + 1) * log_probs), "the first step is "
                               "discounted by gamma**0 = 1: use gamma**d with d from 0."),
                              (-np.sum(expected_adv * gamma ** d * np.exp(log_probs)), "use the log-probabilities, "
                               "not the probabilities.")):
            if not _matches(loss, expected_loss) and _matches(loss, wrong):
                this_hint = _then(remark, hint)
                break
        compare_arrays(loss, expected_loss, exercise=ex, what=f"the actor loss {where}", hint=this_hint, rtol=1e-6)
    return passed(ex, "Your advantages and actor losses match the package's on 4 rollouts.")


# -------------------------------------------------------------------- 10.2
def _epochs(seed=102, depth=6, m=5, n=4):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        T = int(rng.integers(2, depth + 1))
        alive = np.ones((T, m), dtype=bool)
        for j in range(1, m):  # rollout 0 reaches the epoch's last depth, as in training
            alive[int(rng.integers(1, T + 1)):, j] = False
        out.append((np.where(alive, rng.normal(100.0, 30.0, (T, m)) * (1 + np.arange(T))[:, None], 0.0), alive))
    return out


@answers("cartpole_course.rl.actor_critic.DepthStats.standardize",
         "cartpole_course.rl.actor_critic.DepthStats.update")
def standardize_epoch(fn) -> None:
    """Check ``fn(history, r_togo, alive, eps, clamp) -> z`` against :class:`cartpole_course.rl.DepthStats`."""
    from ...rl.actor_critic import DepthStats

    ex = "10.2"
    hint = ("for each depth d separately, take every r_togo at depth d from the history and from this epoch "
            "(only where alive), their mean and sample standard deviation (ddof=1; 0 with one value), then "
            "z = clip((r_togo - mean_d) / (std_d + eps), -clamp, clamp) where alive, 0 elsewhere.")
    for eps, clamp in ((1e-3, 5.0), (1e-3, 1.5)):
        epochs = _epochs()
        stats = DepthStats(6)
        for i, (r, alive) in enumerate(epochs):
            expected = stats.standardize(r, alive, eps=eps, clamp=clamp)
            history = [(h.copy(), a.copy()) for h, a in epochs[:i]]
            got = call_student(fn, history, r.copy(), alive.copy(), eps, clamp, exercise=ex)
            where = f"for epoch {i + 1} (T = {r.shape[0]}, m = {r.shape[1]}, {i} epochs of history, clamp {clamp})"
            this_hint = hint
            values = [np.concatenate([h[d][a[d]] for h, a in [*epochs[:i], (r, alive)] if d < h.shape[0]])
                      for d in range(r.shape[0])]
            pooled = np.concatenate(values)
            candidates = [
                (np.where(alive, np.clip((r - pooled.mean()) / (pooled.std(ddof=1) + eps), -clamp, clamp), 0.0),
                 "you pooled all depths together; the reward-to-go from depth 1 and from depth 999 are very "
                 "different, so each depth keeps its own statistics."),
                (np.where(alive, (r - stats.mean[:r.shape[0], None]) / (stats.std[:r.shape[0], None] + eps), 0.0),
                 "you did not clamp."),
            ]
            ddof0 = np.array([v.std() if v.size else 0.0 for v in values])
            means = np.array([v.mean() for v in values])
            candidates.append((np.where(alive, np.clip((r - means[:, None]) / (ddof0[:, None] + eps), -clamp, clamp),
                                        0.0), "use the sample standard deviation (ddof=1)."))
            if i:
                prev = DepthStats(6)
                for h, a in epochs[:i]:
                    prev.update(h, a)
                T = r.shape[0]
                cnt = prev.count[:T, None]
                z_prev = np.where(cnt > 0, (r - prev.mean[:T, None]) / (prev.std[:T, None] + eps), 0.0)
                candidates.append((np.where(alive, np.clip(z_prev, -clamp, clamp), 0.0),
                                   "you standardised with the history only; include this epoch's values "
                                   "in the statistics first (the chapter's choice)."))
            for wrong, remark in candidates:
                if not _matches(got, expected) and _matches(got, wrong):
                    this_hint = _then(remark, hint)
                    break
            compare_arrays(got, expected, exercise=ex, what=f"the standardised reward-to-go {where}", hint=this_hint,
                           rtol=1e-6, atol=1e-9)
    return passed(ex, "Your standardisation matches cartpole_course.rl.DepthStats over 4 epochs, with two clamps.")


# -------------------------------------------------------------------- 10.3
_CAUSES = {
    "a": "the value network has more weights than the policy",
    "b": "the critic's targets are rewards-to-go of order 100, and the squared loss scales its gradient with the error",
    "c": "the learning rate is too high",
    "d": "the policy has converged, so its gradient is small",
}
_KEYS = ("larger", "orders", "cause", "fix")


def _norm_cases():
    rng = np.random.default_rng(103)
    cases = []
    for pol_scale, val_scale in ((300.0, 2e5), (5.0, 700.0), (40.0, 3e6)):
        cases.append((pol_scale * rng.lognormal(0, 0.3, 50), val_scale * rng.lognormal(0, 0.3, 50)))
    return cases


@answers()  # a diagnosis: reading a plot and naming a cause and a fix; no package function answers it
def read_gradient_plot(fn) -> None:
    """Check ``fn(policy_norms, value_norms) -> dict`` (larger, orders, cause, fix)."""
    from ...rl.actor_critic import FIXES

    ex = "10.3"
    hint = ("'larger' is 'policy' or 'value'; 'orders' is round(log10(median(value_norms / policy_norms))) "
            "computed from the arrays you are given; 'cause' is one letter of CAUSES; 'fix' is the one switch "
            "of FIXES that puts the critic's targets on a scale near 1.")
    for policy_norms, value_norms in _norm_cases():
        got = call_student(fn, policy_norms.copy(), value_norms.copy(), exercise=ex)
        if not isinstance(got, dict) or any(k not in got for k in _KEYS):
            raise CheckFailed(f"Exercise {ex}: return a dict with the keys {list(_KEYS)}, got {got!r}. Hint: {hint}")
        ratio = float(np.median(value_norms / policy_norms))
        if got["larger"] not in ("policy", "value"):
            raise CheckFailed(f"Exercise {ex}: 'larger' must be 'policy' or 'value', got {got['larger']!r}. "
                              f"Hint: {hint}")
        if got["larger"] != "value":
            raise CheckFailed(f"Exercise {ex}: 'larger' is not right: the median of value_norms / policy_norms is "
                              f"{ratio:.3g}. Hint: compare the two arrays, not the plot's colours. {hint}")
        expected_orders = int(round(math.log10(ratio)))
        try:
            orders = int(got["orders"])
        except (TypeError, ValueError):
            raise CheckFailed(f"Exercise {ex}: 'orders' must be an integer, got {got['orders']!r}. Hint: {hint}")
        if orders != expected_orders:
            remark = (f"the median ratio is {ratio:.3g}, so log10 of it is {math.log10(ratio):.2f}. "
                      "Compute it from the arrays (each call gets different ones); do not type a number.")
            raise CheckFailed(f"Exercise {ex}: 'orders' is not right.\n  expected: {expected_orders}\n  got:      "
                              f"{got['orders']!r}\nHint: {_then(remark, hint)}")
    cause = got["cause"]
    why = {"a": "the value network here is smaller than the policy (32 hidden units against 32-32): size "
                "cannot explain a factor of a thousand.",
           "c": "the norms are measured before the optimiser's step, so the learning rate does not enter them.",
           "d": "the policy's gradient is small compared with the value's, but the vanilla policy balances "
                "nothing: it has not converged."}
    if cause != "b":
        raise CheckFailed(f"Exercise {ex}: 'cause' is not right: {cause!r}. Hint: "
                          f"{_then(why.get(cause, 'choose one of the letters a, b, c, d.'), hint)}")
    fix = got["fix"]
    why_fix = {"huber": "the Huber loss caps each sample's pull at delta, but the targets stay of order 100, "
                        "and so do the critic's outputs.",
               "clip_gradients": "clamping limits the gradient after it is computed: the plotted norm is "
                                 "measured before clamping.",
               "adam": "Adam rescales the step, not the gradient the plot shows.",
               "regularize": "L2 adds a small multiple of the weights; it does not touch the targets.",
               "cos_sin": "the inputs do not set the scale of the critic's targets."}
    if fix != "standardize":
        if fix not in FIXES:
            raise CheckFailed(f"Exercise {ex}: 'fix' must be one of {list(FIXES)}, got {fix!r}. Hint: {hint}")
        raise CheckFailed(f"Exercise {ex}: 'fix' is not right: {fix!r}. Hint: {_then(why_fix[fix], hint)}")
    return passed(ex, "You read the plot: the critic's gradient is orders of magnitude larger because its targets "
                      "are large, and standardising them is the fix that addresses the scale.")


# -------------------------------------------------------------------- 10.4
def _feature_rows(fn, states, ex, hint):
    got = call_student(fn, states.copy(), exercise=ex)
    try:
        f = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(f"Exercise {ex}: return an array of numbers, got {type(got).__name__}. Hint: {hint}")
    if f.ndim != 2 or f.shape[0] != states.shape[0]:
        raise CheckFailed(f"Exercise {ex}: for states of shape {states.shape} return features of shape "
                          f"({states.shape[0]}, k), one row per state, got shape {f.shape}. Hint: {hint}")
    if not np.all(np.isfinite(f)):
        raise CheckFailed(f"Exercise {ex}: your features are not all finite. Hint: {hint}")
    return f


@answers("cartpole_course.task.CartPoleTask.observe")  # the blog task observes exactly these features
def turn_proof_features(fn) -> None:
    """Check ``fn(states) -> features`` (N, k): the same after a full turn, continuous, informative."""
    ex = "10.4"
    hint = ("the features must be the same for theta and theta + 2 pi k, change little when theta crosses "
            "pi (hanging straight down), and still tell upright from hanging, leaning left from right, and "
            "keep x, x_dot and theta_dot. Functions of the angle with period 2 pi do that; which pair?")
    rng = np.random.default_rng(104)
    base = np.column_stack([rng.uniform(-4, 4, 50), rng.normal(0, 2, 50), rng.uniform(-np.pi, np.pi, 50),
                            rng.normal(0, 3, 50)])
    f0 = _feature_rows(fn, base, ex, hint)
    scale = np.abs(f0).max() + 1e-12
    for k in (1, -2, 5):
        turned = base + [0, 0, 2 * np.pi * k, 0]
        fk = _feature_rows(fn, turned, ex, hint)
        if not np.allclose(fk, f0, atol=1e-6 * scale + 1e-9):
            raise CheckFailed(f"Exercise {ex}: a pole that has turned over {k:+d} times (theta + 2 pi x {k}) "
                              f"gives other features than the same pole before. The network would have to "
                              f"learn every turn anew. Hint: {hint}")
    eps = 1e-4
    near = np.array([[0.5, 0.1, np.pi - eps, 0.2], [0.5, 0.1, -np.pi + eps, 0.2]])
    fn_near = _feature_rows(fn, near, ex, hint)
    if np.abs(fn_near[0] - fn_near[1]).max() > 1e-2 * (np.abs(fn_near).max() + 1e-12) + 1e-3:
        raise CheckFailed(f"Exercise {ex}: the features jump where theta crosses pi (the pole hanging straight "
                          f"down): theta = pi - 1e-4 and theta = -pi + 1e-4 are the same pole. "
                          f"Hint: wrapping the angle into (-pi, pi] still leaves that jump. {hint}")
    pairs = [
        ("upright (theta = 0) from hanging (theta = pi)", [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, np.pi, 0.0]),
        ("leaning right (theta = 0.3) from leaning left (theta = -0.3)", [0.0, 0.0, 0.3, 0.0],
         [0.0, 0.0, -0.3, 0.0]),
        ("two cart positions", [1.0, 0.0, 0.2, 0.0], [-1.0, 0.0, 0.2, 0.0]),
        ("two cart velocities", [0.0, 1.0, 0.2, 0.0], [0.0, -1.0, 0.2, 0.0]),
        ("two angular velocities", [0.0, 0.0, 0.2, 1.0], [0.0, 0.0, 0.2, -1.0]),
    ]
    for label, a, b in pairs:
        f = _feature_rows(fn, np.array([a, b]), ex, hint)
        if np.allclose(f[0], f[1], atol=1e-9):
            extra = ""
            if "leaning" in label:
                extra = " cos(theta) alone is the same for theta and -theta."
            raise CheckFailed(f"Exercise {ex}: your features cannot tell {label}.{extra} Hint: {hint}")
    return passed(ex, "Your features are the same after any number of turns, continuous where the pole hangs "
                      "down, and keep what the policy needs.")


# -------------------------------------------------------------------- 10.5
#: The switches of exercise 10.5 (the six fixes, then the advantage), and the four answers each may get.
SWITCHES = ("cos_sin", "huber", "standardize", "clip_gradients", "regularize", "adam", "advantage")
EFFECTS = ("both", "policy only", "value only", "neither")

#: The run each switch is flipped from: the stabilised defaults, one short epoch, with the Huber δ and the
#: gradient clamp made small so that each one acts on this epoch (with δ = 1 and a clamp of 1, a small
#: epoch may have no error above δ or no gradient element above the clamp).
_EFFECTS: dict = {}  # switch_effects(), once per process

SWITCH_RUN = dict(epochs=1, rollouts=8, depth=60, seed=0, huber_delta=0.05, max_gradient=1e-3, progress=False)


def switch_effects() -> dict:
    """Which networks' first update each switch of :data:`SWITCHES` changes, measured: switch -> one of EFFECTS.

    Trains one epoch of :data:`SWITCH_RUN` from :meth:`ActorCriticConfig.stabilised`, and again with one
    switch flipped (a fix turned off; the advantage ``"reward_to_go"`` changed to ``"td"``), and compares
    each network's weights after the update exactly (the same seed plays the same rollouts with the same
    initial networks; with ``cos_sin`` off the networks' inputs, and so their shapes, differ). Measured
    once per process (about 3 s).
    """
    if _EFFECTS:
        return dict(_EFFECTS)
    import torch

    from ...rl.actor_critic import ActorCriticConfig, train

    def weights(**flip):
        run = train(ActorCriticConfig.stabilised(**{**SWITCH_RUN, **flip}))
        return [[p.detach().clone() for p in net.parameters()] for net in (run.policy, run.value)]

    def same(a, b):
        return len(a) == len(b) and all(x.shape == y.shape and torch.equal(x, y) for x, y in zip(a, b))

    base = weights()
    out = {}
    for switch in SWITCHES:
        policy, value = weights(**({"advantage": "td"} if switch == "advantage" else {switch: False}))
        changed = (not same(policy, base[0]), not same(value, base[1]))
        out[switch] = {(True, True): "both", (True, False): "policy only", (False, True): "value only",
                       (False, False): "neither"}[changed]
    _EFFECTS.update(out)
    return dict(out)


# a prediction: block what would measure it instead of reasoning it out
@answers("cartpole_course.checks.actor_critic.switch_effects", "cartpole_course.rl.actor_critic.train",
         "cartpole_course.rl.actor_critic.epoch_update", "cartpole_course.rl.actor_critic_batched.train_batched")
def switch_prediction(fn) -> None:
    """Check ``fn() -> dict``: for each switch of :data:`SWITCHES`, which networks' update it changes.

    All seven must be right. Every wrong prediction gets one message: it names
    no switch, no expected effect and no count, so that changing one answer
    and resubmitting locates nothing. The message says how to trace a switch
    through an epoch's update, and where the chapter writes that update.
    """
    ex = "10.5"
    got = call_student(fn, exercise=ex)
    if not isinstance(got, dict) or set(got) != set(SWITCHES):
        raise CheckFailed(f"Exercise {ex}: return a dict with exactly the keys {list(SWITCHES)}, got {got!r}. "
                          f"Hint: one entry per switch, each one of {list(EFFECTS)}.")
    for switch in SWITCHES:
        if got[switch] not in EFFECTS:
            raise CheckFailed(f"Exercise {ex}: {switch!r}: say one of {list(EFFECTS)}, got {got[switch]!r}. "
                              "Hint: use the four answers of the exercise, exactly as written.")
    got = judge_first(ex, {switch: got[switch] for switch in SWITCHES})  # a prediction counts on its first answer
    truth = switch_effects()
    if any(got[switch] != truth[switch] for switch in SWITCHES):
        raise CheckFailed(
            f"Exercise {ex}: your prediction does not match what one epoch of the package does. The check does "
            "not say which switch is off, nor how many: trace each switch again rather than changing answers. "
            "Hint: an epoch computes, in order, the critic's targets, the critic's values U(s) before any "
            "step, the advantage from those targets and values, the critic's loss and the actor's loss; each "
            "network then gets its gradient, shaped (clamped, then L2 added) and applied by its own "
            "optimiser. For each switch, find the first quantity of that chain it changes, and follow which "
            "of the two losses, gradients or steps that quantity reaches. Remember that the advantage is "
            "computed with the critic before its update, and that the actor's loss does not contain the "
            "critic's loss. The chapter's section \"The algorithm, and its six switches\", and epoch_update in "
            "cartpole_course/rl/actor_critic.py, write the chain out.")
    return passed(ex, "All seven switches traced right.")
