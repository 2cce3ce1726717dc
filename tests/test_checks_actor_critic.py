"""The checkers of chapter 10 pass a correct answer, fail a wrong one helpfully, and spot a stub."""

import numpy as np
from checker_contract import checker_contract, one_message_for_every_wrong_answer

from cartpole_course import checks
from cartpole_course.checks import actor_critic as ac_checks


# ------------------------------------------------------------ correct answers
def _r_togo(rewards, gamma):
    out, running = np.zeros(len(rewards)), 0.0
    for d in reversed(range(len(rewards))):
        running = rewards[d] + gamma * running
        out[d] = running
    return out


def advantages_ok(rewards, values, log_probs, gamma):
    adv = _r_togo(rewards, gamma) - values
    return adv, -np.sum(adv * gamma ** np.arange(len(rewards)) * log_probs)


def _depth_values(history, r_togo, alive, d):
    vals = [h[d][a[d]] for h, a in history if d < h.shape[0]]
    return np.concatenate(vals + [r_togo[d][alive[d]]])


def standardize_ok(history, r_togo, alive, eps, clamp):
    z = np.zeros_like(r_togo)
    for d in range(r_togo.shape[0]):
        v = _depth_values(history, r_togo, alive, d)
        sd = v.std(ddof=1) if v.size > 1 else 0.0
        z[d] = np.where(alive[d], np.clip((r_togo[d] - v.mean()) / (sd + eps), -clamp, clamp), 0.0)
    return z


def gradient_plot_ok(policy_norms, value_norms):
    return {"larger": "value", "orders": round(np.log10(np.median(value_norms / policy_norms))), "cause": "b",
            "fix": "standardize"}


def features_ok(states):
    x, v, th, w = states.T
    return np.column_stack([x, v, np.cos(th), np.sin(th), w])


# --------------------------------------------------------------- wrong answers
def advantages_td(rewards, values, log_probs, gamma):
    adv = rewards + gamma * np.append(values[1:], 0.0) - values
    return adv, -np.sum(adv * gamma ** np.arange(len(rewards)) * log_probs)


def advantages_sign(rewards, values, log_probs, gamma):
    adv, loss = advantages_ok(rewards, values, log_probs, gamma)
    return -adv, loss


def advantages_no_discount(rewards, values, log_probs, gamma):
    adv, _ = advantages_ok(rewards, values, log_probs, gamma)
    return adv, -np.sum(adv * log_probs)


def advantages_loss_sign(rewards, values, log_probs, gamma):
    adv, loss = advantages_ok(rewards, values, log_probs, gamma)
    return adv, -loss


def standardize_pooled(history, r_togo, alive, eps, clamp):
    v = np.concatenate([_depth_values(history, r_togo, alive, d) for d in range(r_togo.shape[0])])
    return np.where(alive, np.clip((r_togo - v.mean()) / (v.std(ddof=1) + eps), -clamp, clamp), 0.0)


def standardize_no_clamp(history, r_togo, alive, eps, clamp):
    return standardize_ok(history, r_togo, alive, eps, 1e9)


def standardize_ddof0(history, r_togo, alive, eps, clamp):
    z = np.zeros_like(r_togo)
    for d in range(r_togo.shape[0]):
        v = _depth_values(history, r_togo, alive, d)
        z[d] = np.where(alive[d], np.clip((r_togo[d] - v.mean()) / (v.std() + eps), -clamp, clamp), 0.0)
    return z


def gradient_plot_policy(policy_norms, value_norms):
    return {**gradient_plot_ok(policy_norms, value_norms), "larger": "policy"}


def gradient_plot_typed(policy_norms, value_norms):
    return {**gradient_plot_ok(policy_norms, value_norms), "orders": 3}


def gradient_plot_lr(policy_norms, value_norms):
    return {**gradient_plot_ok(policy_norms, value_norms), "cause": "c"}


def gradient_plot_clip(policy_norms, value_norms):
    return {**gradient_plot_ok(policy_norms, value_norms), "fix": "clip_gradients"}


def features_raw(states):
    return states.copy()


def features_wrapped(states):
    out = states.copy()
    out[:, 2] = (out[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return out


def features_cos_only(states):
    x, v, th, w = states.T
    return np.column_stack([x, v, np.cos(th), w])


def features_no_velocity(states):
    x, v, th, w = states.T
    return np.column_stack([x, np.cos(th), np.sin(th), w])


CASES = [
    ("rollout_advantages", "10.1", advantages_ok,
     [(advantages_td, "one-step TD advantage"), (advantages_sign, "wrong sign"),
      (advantages_no_discount, "left out the discount"), (advantages_loss_sign, "loss has the wrong sign")]),
    ("standardize_epoch", "10.2", standardize_ok,
     [(standardize_pooled, "pooled all depths"), (standardize_no_clamp, "did not clamp"),
      (standardize_ddof0, "ddof=1")]),
    ("read_gradient_plot", "10.3", gradient_plot_ok,
     [(gradient_plot_policy, "'larger' is not right"), (gradient_plot_typed, "do not type a number"),
      (gradient_plot_lr, "learning rate does not enter"), (gradient_plot_clip, "measured before clamping")]),
    ("turn_proof_features", "10.4", features_ok,
     [(features_raw, "turned over"), (features_wrapped, "jump where theta crosses pi"),
      (features_cos_only, "cos(theta) alone"), (features_no_velocity, "two cart velocities")]),
]


# 10.5: which networks' update each switch changes (the structure of epoch_update, traced by hand)
SWITCH_TRUTH = {"cos_sin": "both", "huber": "value only", "standardize": "both", "clip_gradients": "both",
                "regularize": "both", "adam": "both", "advantage": "policy only"}


def switches_ok():
    return dict(SWITCH_TRUTH)


def switches_huber_both():  # the in-text question's own trap: the Huber loss reaches the policy
    return {**SWITCH_TRUTH, "huber": "both"}


def switches_advantage_both():
    return {**SWITCH_TRUTH, "advantage": "both"}


def switches_all_both():
    return {k: "both" for k in SWITCH_TRUTH}


def switches_missing():
    return {k: v for k, v in SWITCH_TRUTH.items() if k != "advantage"}


def switches_label():
    return {**SWITCH_TRUTH, "huber": "critic"}


CASES.append(("switch_prediction", "10.5", switches_ok,
              [(switches_huber_both, "does not match what one epoch"), (switches_missing, "exactly the keys"),
               (switches_label, "one of ['both'")]))


globals().update(checker_contract(ac_checks, CASES))


def test_switch_effects_are_measured_as_traced():
    """The checker's measurement agrees with the update traced by hand (epoch_update's structure)."""
    assert ac_checks.switch_effects() == SWITCH_TRUTH


def test_a_wrong_switch_prediction_does_not_give_the_truth_away():
    """One switch wrong, two, or all: the same message, naming no switch, no effect and no count (issue 28)."""
    def two_wrong():
        return {**SWITCH_TRUTH, "huber": "both", "advantage": "neither"}

    one_message_for_every_wrong_answer(
        checks.switch_prediction, "10.5", [switches_huber_both, two_wrong, switches_advantage_both, switches_all_both],
        hidden=["policy only", "value only", "neither", "cos_sin", "huber", "standardize", "clip_gradients",
                "regularize", "adam", "'td'", "reward_to_go"],
        hidden_patterns=[r"\b[0-7] (of|out of) 7\b", r"\b[0-7] (right|wrong|switches? (is|are) off)\b"])
