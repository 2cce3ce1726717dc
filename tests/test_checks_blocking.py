"""Calling the course's own answer is not an answer: the blocking of checks/_block.py.

For every exercise whose answer the package exports, a "cheat" that calls the
package's answer passes the check when blocking is off (so the cheat really is
an answer) and fails with "write this yourself; the course's version is not
available here" when it is on; the names are back afterwards. Blocking is on
by default, in a student's self-check as in the grader, with the same message;
only ``set_blocking(False)`` or ``CARTPOLE_COURSE_BLOCK_REFERENCES=0`` turns it
off. Every checker
declares its answers (an empty declaration is a statement too), and every
declared name exists.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import cartpole_course
from cartpole_course import checks, energy, lqr, lqr_design, metrics, pfl, search
from cartpole_course import symbolic as sym
from cartpole_course.basins import basin_of_attraction
from cartpole_course.checks import BLOCKED_MESSAGE, CheckFailed, NotAttempted, ReferenceBlocked, _block
from cartpole_course.linearization import linearize
from cartpole_course.mpc import solve_constrained_lqr
from cartpole_course.physics import derivatives
from cartpole_course import rewards as rl_rewards
from cartpole_course.rl import stats as rl_stats
from cartpole_course.rl.reinforce import reward_to_go

CHECK_MODULES = ("eom", "linearisation", "lqr", "limits", "swingup", "lqr_trees", "rl", "rewards",
                 "actor_critic", "value_based", "comparison")


def all_checkers():
    import importlib

    out = {}
    for name in CHECK_MODULES:
        module = importlib.import_module(f"cartpole_course.checks.{name}")
        for checker in module.__all__:
            out[checker] = getattr(module, checker)
    return out


# ---------------------------------------------------------------- the cheats
def _scalar_riccati_cheat(a, b, r_s, r_a):
    V = np.zeros((1, 1))
    for _ in range(300):
        K, V = lqr.riccati_step(V, np.array([[a]]), np.array([[b]]), np.array([[r_s]]), np.array([[r_a]]))
    return float(V[0, 0]), float(K[0, 0])


def _slide_cheat(next_state, k, checkpoints=(-1.8, 1.8), tolerance=0.05):
    ref = rl_rewards.SlideReward(checkpoints, tolerance)
    reward, new_k = ref.step(np.zeros_like(next_state), None, next_state, np.asarray(k))
    return reward, new_k, ref.extras(new_k)


def _stats_cheat(lengths, threshold):
    s = rl_stats.episode_stats(lengths)
    return {"mean": s["mean"], "std": s["std"], "sem": s["sem"], "max": s["max"],
            "above": float(np.mean(lengths >= threshold))}


def _ci_cheat(a, b, n_boot, level, rng):
    ci = rl_stats.bootstrap_diff_ci(a, b, n_boot=n_boot, level=level, seed=0)
    return ci.low, ci.high


def _verdict_cheat(before, after):
    verdict = rl_stats.bootstrap_diff_ci(before, after, n_boot=20_000, seed=0).verdict
    return {"b higher": "yes", "b lower": "no", "cannot tell": "cannot tell"}[verdict]


@functools.lru_cache(maxsize=1)
def _swing_up_run(extra_reference: tuple):
    """The search run (about 10 s), kept for the blocked second call."""
    params = cartpole_course.CartPoleParams.blog()
    references = np.vstack([search.reference_states(), np.asarray(extra_reference, dtype=float)])
    return search.swing_up(np.array([0.0, 0.0, np.pi, 0.0]), 25, params,
                           search.reference_gains(params, references), references)


def _swing_up_cheat(extra_reference):
    run = _swing_up_run(tuple(np.asarray(extra_reference, dtype=float).tolist()))
    return float(metrics.upright_time(run.times, run.states, 0.05))


def _integrators_cheat(simulators):
    """Replay one step of each simulator with the package's step for each integrator."""
    params = cartpole_course.CartPoleParams()
    s0 = np.array([0.1, -0.2, 0.3, 0.5])
    names = {}
    for label, simulator in simulators.items():
        got = np.asarray(simulator(s0, 1.0))
        names[label] = next(n for n in ("euler", "semi-implicit", "rk4")
                            if np.allclose(got, cartpole_course.step(s0, 1.0, params.replace(integrator=n))))
    return names


def _wrong_entry_cheat(A, B, state_ref, params):
    _, A0, B0 = linearize(params, state_ref)
    dA, dB = np.abs(A - A0), np.abs(B - B0)
    if dA.max() >= dB.max():
        i, j = np.unravel_index(int(np.argmax(dA)), dA.shape)
        return "A", int(i), int(j)
    return "B", int(np.argmax(dB[:, 0])), 0


def _tile_cheat(state, low, high, n_tilings, tiles_per_dim):
    from cartpole_course.rl import TileCoder

    return TileCoder(low, high, n_tilings, tiles_per_dim).indices(state)


def _sarsa_update_cheat(w, tiles, a, rewards, boot_tiles, boot_a, alpha, gamma):
    from cartpole_course.rl import nstep_return

    w = np.array(w, dtype=float)
    G = nstep_return(rewards, gamma, None if boot_tiles is None else w[boot_a, boot_tiles].sum())
    w[a, tiles] += alpha / len(tiles) * (G - w[a, tiles].sum())
    return w


def _epsilon_greedy_cheat(q, epsilon, rng):
    from cartpole_course.rl import epsilon_greedy

    return int(epsilon_greedy(np.asarray(q)[None], epsilon, rng.random((1, 2)))[0])


def _cost_to_go_cheat():
    from cartpole_course.checks.value_based import _mountain_car_policy

    policy = _mountain_car_policy(104)
    probe = np.array([[-0.5, 0.0], [-1.0, 0.0], [-0.5, 0.04]], dtype=np.float32)
    cost = policy.cost_to_go(probe)
    return {"steps_from_rest": float(cost[0]), "first_push": ["left", "nothing", "right"][int(policy.act(probe[:1])[0])],
            "left_wall_or_valley": "left wall" if cost[1] < cost[0] else "valley",
            "moving_right_helps": bool(cost[2] < cost[0])}


def _advantages_cheat(rewards, values, log_probs, gamma):
    from cartpole_course.rl.actor_critic import actor_loss

    adv = reward_to_go(rewards, gamma) - values
    return adv, float(actor_loss(adv, gamma ** np.arange(rewards.size), log_probs, 1))


def _standardize_cheat(history, r_togo, alive, eps, clamp):
    from cartpole_course.rl.actor_critic import DepthStats

    stats = DepthStats(max([r_togo.shape[0], *(h.shape[0] for h, _ in history)]))
    for h, a in history:
        stats.update(h, a)
    return stats.standardize(r_togo, alive, eps=eps, clamp=clamp)


def _features_cheat(states):
    from cartpole_course.rl import blog_task

    return blog_task().observe(states, None)


def _tvlqr_step_cheat(S_next, A, B, Q, R):
    K, V = lqr.riccati_step(-S_next, A, B, -Q, -np.array([[R]]))
    return K.reshape(4), -V


def _select_node_cheat(state, xs, Ss, rhos):
    from cartpole_course.lqr_trees import quadratic_forms

    V = quadratic_forms(np.asarray(state)[None], xs, Ss)[0]
    inside = V <= rhos
    return int(np.argmin(np.where(inside, V, np.inf))) if inside.any() else int(np.argmin(V / rhos))


def _shrink_levels_cheat(rho, nodes, values, left, success, entry_step):
    from cartpole_course.lqr_trees_build import TreeRun, shrunk_levels

    run = TreeRun(nodes.shape[1], nodes.shape[0] - 1)
    run.visit_node[:], run.visit_value[:] = nodes, values
    run.left[:], run.success[:], run.entry_step[:] = left, success, entry_step
    return shrunk_levels(rho, run)


def _predict_tree_cheat():
    from cartpole_course.checks.lqr_trees import prediction_truth

    return list(prediction_truth())


def _paired_cheat(a, b, n_boot, seed):
    ci = rl_stats.paired_bootstrap_diff_ci(a, b, n_boot=n_boot, level=0.95, seed=seed)
    return ci.low, ci.high


#: checker -> a function that answers it with the package's own answer
def _length_cheat():  # the checker's own measurement, called for both rows
    from cartpole_course import compare
    from cartpole_course.checks.comparison import worst_length_success

    def worst(name):
        return worst_length_success(compare.build_contestants(names=[name])[0][0])

    return {"choice": "clamped LQR", "property": "worst_length_success", "value": worst("clamped LQR"),
            "alternative": "REINFORCE", "alternative_value": worst("REINFORCE")}


CHEATS = {
    "pole_kinetic_energy": lambda x_dot, theta, theta_dot, m_p, ell: (
        sym.pole_translational_kinetic_energy() + sym.pole_rotational_kinetic_energy()),
    "cartpole_derivatives": lambda state, force, params: derivatives(state, force, params),
    "accelerations_from_lagrangian": lambda L, x, theta, F, t: sym.gymnasium_closed_form(),
    "dthetaddot_dtheta": lambda params: linearize(params, np.zeros(4))[1][3, 2],
    "augmented_euler_system": lambda f0, A, B, ref, dt: lqr.discretize_euler(*lqr.augment_affine(f0, A, B, ref), dt),
    "zoh_discretize": lambda A, B, dt: lqr.discretize_zoh(A, B, dt),
    "scalar_riccati": _scalar_riccati_cheat,
    "riccati_step": lambda V, Ts, Ta, Rs, Ra: lqr.riccati_step(V, Ts, Ta, Rs, Ra),
    "finite_horizon": lambda Ts, Ta, Rs, Ra, horizon: lqr.finite_horizon_lqr(Ts, Ta, Rs, Ra, horizon),
    "constrained_plan": lambda Ts, Ta, Rs, Ra, s0, horizon, limit: solve_constrained_lqr(
        Ts, Ta, Rs, Ra, s0, horizon, limit).actions,
    "basin_success": lambda policy, th, om, params, limit, steps, hold, tol: basin_of_attraction(
        policy, th, om, params, steps=steps, force_limit=limit, hold_steps=hold).success,
    "largest_recoverable_angle": lambda policy, params, limit: checks.limits.recoverable_angle(limit),
    "search_reward": lambda states, x_max: search.search_reward(states, x_max),
    "pole_energy": lambda states, params: energy.pendulum_energy(states, params),
    "affine_gain": lambda params, ref, horizon: search.reference_gains(params, [ref], horizon=horizon)[0],
    "swing_up_time": _swing_up_cheat,
    "identify_integrators": _integrators_cheat,
    "wrong_jacobian_entry": _wrong_entry_cheat,
    "uncontrollable_eigenvalues": lambda Ts, Ta: lqr_design.uncontrollable_modes(Ts, Ta),
    "collocated_force": lambda states, u, params: pfl.collocated_force(states, u, params),
    "reward_to_go": lambda rewards, gamma: reward_to_go(rewards, gamma),
    "baseline_stats": _stats_cheat,
    "bootstrap_diff_ci": _ci_cheat,
    "change_helped": _verdict_cheat,
    "balance_reward": lambda s, a, s2, x0=0.0: rl_rewards.balance_reward(s, a, s2, x0=x0),
    "oscillation_reward": lambda s, a, s2: rl_rewards.oscillation_reward(s, a, s2),
    "slide_step": _slide_cheat,
    "tile_indices": _tile_cheat,
    "sarsa_update": _sarsa_update_cheat,
    "epsilon_greedy_action": _epsilon_greedy_cheat,
    "read_cost_to_go": _cost_to_go_cheat,
    "tvlqr_step": _tvlqr_step_cheat,
    "select_node": _select_node_cheat,
    "shrink_levels": _shrink_levels_cheat,
    "predict_tree": _predict_tree_cheat,
    "heavy_pole_prediction": lambda: __import__("cartpole_course.checks.comparison",
                                                fromlist=["heavy_pole_truth"]).heavy_pole_truth(),
    "paired_success_ci": _paired_cheat,
    "uncertain_length_choice": _length_cheat,
    "point_mass_accelerations": lambda state, force, params: __import__(
        "cartpole_course.checks.eom", fromlist=["point_mass_truth"]).point_mass_truth(state, force, params),
    "relative_error_coefficient": lambda params: __import__(
        "cartpole_course.checks.linearisation",
        fromlist=["taylor_error_coefficient"]).taylor_error_coefficient(params),
    "predict_weight_scaling": lambda: __import__(
        "cartpole_course.checks.lqr", fromlist=["weight_scaling_truth"]).weight_scaling_truth(),
    "lyapunov_angles": lambda P, level: __import__(
        "cartpole_course.checks.limits", fromlist=["ellipsoid_angles"]).ellipsoid_angles(P, level),
    "differing_forces": lambda K, reference, force_limit: __import__(
        "cartpole_course.checks.swingup",
        fromlist=["differing_interval"]).differing_interval(K, reference, force_limit),
    "predict_more_points": lambda: __import__(
        "cartpole_course.checks.lqr_trees", fromlist=["more_points_truth"]).more_points_truth(),
    "predict_cap": lambda: __import__("cartpole_course.checks.value_based", fromlist=["cap_truth"]).cap_truth(),
    "switch_prediction": lambda: __import__("cartpole_course.checks.actor_critic",
                                            fromlist=["switch_effects"]).switch_effects(),
    "sweep_reward": lambda s, a, s2, memory: __import__(
        "cartpole_course.checks.rewards", fromlist=["sweep_reference"]).sweep_reference(s, a, s2, memory),
    "optimal_baseline": lambda w, r_left, r_right: __import__(
        "cartpole_course.checks.rl", fromlist=["bandit_moments"]).bandit_moments(w, r_left, r_right)["b_star"],
    "baseline_helps": lambda: [r[0] < 1 for r in __import__(
        "cartpole_course.checks.rl", fromlist=["baseline_variance_ratios"]).baseline_variance_ratios()],


    "rollout_advantages": _advantages_cheat,
    "standardize_epoch": _standardize_cheat,
    "turn_proof_features": _features_cheat,
}


def test_every_checker_declares_its_answers():
    undeclared = [name for name, fn in all_checkers().items() if not hasattr(fn, "answers")]
    assert not undeclared, (
        f"checkers without @answers(...): {undeclared}. Declare the package functions that answer the "
        "exercise (or @answers() with a comment when there are none); see cartpole_course/checks/__init__.py")


def test_every_declared_answer_exists():
    for name, fn in all_checkers().items():
        for path in fn.answers:
            _block.resolve(path)  # raises ValueError naming the path


def test_every_declared_answer_has_a_cheat():
    declared = {name for name, fn in all_checkers().items() if fn.answers}
    assert declared == set(CHEATS), f"add a cheat to CHEATS for {sorted(declared - set(CHEATS))}"


@pytest.mark.parametrize("name", sorted(CHEATS))
def test_a_cheat_passes_unblocked_and_fails_blocked(name, capsys, blocking):
    checker = getattr(checks, name)
    originals = {p: _block.resolve(p)[2] for p in checker.answers}
    _block.set_blocking(False)
    checker(CHEATS[name])
    assert "passed" in capsys.readouterr().out
    _block.set_blocking(True)
    with pytest.raises(ReferenceBlocked, match="write this yourself; the course's version is not available here"):
        checker(CHEATS[name])
    for path, original in originals.items():
        assert _block.resolve(path)[2] is original, f"{path} was not put back"


def test_the_students_own_namespace_is_cleaned(blocking):
    ns = {}
    exec("from cartpole_course import derivatives as d\n"
         "def cheat(state, force, params):\n    return d(state, force, params)\n", ns)
    with pytest.raises(ReferenceBlocked, match="cartpole_course.physics.derivatives") as info:
        checks.cartpole_derivatives(ns["cheat"])
    assert "Exercise 2.3" in str(info.value) and BLOCKED_MESSAGE in str(info.value)
    assert ns["d"] is derivatives and cartpole_course.derivatives is derivatives


def test_a_caught_block_still_fails(blocking):
    def sneaky(V, Ts, Ta, Rs, Ra):
        try:
            return lqr.riccati_step(V, Ts, Ta, Rs, Ra)
        except Exception:
            return np.zeros((Ta.shape[1], Ts.shape[0])), V

    with pytest.raises(ReferenceBlocked, match="cartpole_course.lqr.riccati_step"):
        checks.riccati_step(sneaky)


def test_blocked_names_come_back_after_an_interrupt():
    original = lqr.riccati_step
    with pytest.raises(KeyboardInterrupt):
        with _block.blocked(["cartpole_course.lqr.riccati_step"]):
            assert lqr.riccati_step is not original and cartpole_course.riccati_step is not original
            raise KeyboardInterrupt
    assert lqr.riccati_step is original and cartpole_course.riccati_step is original


def test_a_blocked_method_comes_back_as_it_was():
    cls = rl_rewards.SlideReward
    before = dict(vars(cls))
    with _block.blocked(["cartpole_course.rewards.SlideReward.step"]):
        with pytest.raises(ReferenceBlocked):
            cls().step(np.zeros((1, 4)), None, np.zeros((1, 4)), np.zeros(1, dtype=int))
    assert dict(vars(cls)) == before


def test_the_checker_itself_may_use_the_answer(blocking, capsys):
    def own(V, Ts, Ta, Rs, Ra):
        K = -np.linalg.solve(Ta.T @ V @ Ta + Ra, Ta.T @ V @ Ts)
        return K, Rs + Ts.T @ V @ Ts + Ts.T @ V @ Ta @ K

    checks.riccati_step(own)  # the checker calls lqr.riccati_step for the expected value
    assert "✓ Exercise 4.2 passed." in capsys.readouterr().out


def test_stub_is_still_not_attempted(blocking):
    def stub(*args):
        raise NotImplementedError("Exercise 4.2: write it")

    with pytest.raises(NotAttempted):
        checks.riccati_step(stub)


_SELF_CHECK = """
import json, numpy as np
from cartpole_course import checks, lqr
def riccati_step(V, Ts, Ta, Rs, Ra):  # the student's shortcut: the course's own answer
    return lqr.riccati_step(V, Ts, Ta, Rs, Ra)
out = {"enabled": checks.blocking_enabled()}
try:
    checks.riccati_step(riccati_step)
    out["result"] = "passed"
except checks.CheckFailed as exc:
    out["result"], out["message"] = type(exc).__name__, str(exc)
print(json.dumps(out))
"""


def _self_check(env_value):
    """Run _SELF_CHECK in a fresh interpreter, as a student's notebook would, with the variable set or unset."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != _block._ENV}
    if env_value is not None:
        env[_block._ENV] = env_value
    done = subprocess.run([sys.executable, "-c", _SELF_CHECK], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_on_by_default_in_self_check_with_the_graders_message(blocking):
    """A student's self-check (nothing set) blocks, and says what the gradebook says (issue 28)."""
    got = _self_check(None)
    assert got["enabled"] and got["result"] == "ReferenceBlocked", got
    assert BLOCKED_MESSAGE in got["message"] and "Exercise 4.2" in got["message"]
    with pytest.raises(ReferenceBlocked) as info:  # the grader's way: set_blocking(True) (grade.kernel_setup)
        checks.riccati_step(lambda V, Ts, Ta, Rs, Ra: lqr.riccati_step(V, Ts, Ta, Rs, Ra))
    assert got["message"] == str(info.value)


def test_only_an_explicit_switch_turns_it_off(capsys, monkeypatch):
    """The course's own tests may turn blocking off: set_blocking(False), or the variable set to 0."""
    assert _self_check("0")["result"] == "passed"
    before = _block.blocking_enabled()
    try:
        _block.set_blocking(False)
        checks.zoh_discretize(CHEATS["zoh_discretize"])
        assert "passed" in capsys.readouterr().out
    finally:
        _block.set_blocking(before)
    for value, on in (("", True), ("1", True), ("yes", True), ("anything", True), ("0", False), ("False", False),
                      (" off ", False), ("NO", False)):
        monkeypatch.setenv(_block._ENV, value)
        assert _block._from_environment() is on, value
    monkeypatch.delenv(_block._ENV)
    assert _block._from_environment() is True


def test_unknown_answer_is_named():
    with pytest.raises(ValueError, match="cartpole_course.lqr.no_such_function"):
        with _block.blocked(["cartpole_course.lqr.no_such_function"]):
            pass
    with pytest.raises(TypeError, match="dotted paths"):
        _block.answers("riccati_step")


def test_blocked_error_is_a_check_failure():
    assert issubclass(ReferenceBlocked, CheckFailed) and not issubclass(ReferenceBlocked, NotAttempted)
    assert math.isfinite(1.0)


def test_blocking_a_moved_function_blocks_and_restores_it_under_both_names():
    """A module that moved is in sys.modules under its old name too: it is blocked once, and restored."""
    import cartpole_course
    import cartpole_course.control.lqr as new
    import cartpole_course.lqr as old
    from cartpole_course.checks import ReferenceBlocked, blocked

    f = new.riccati_step
    with blocked(["cartpole_course.lqr.riccati_step"]):
        assert old.riccati_step is new.riccati_step is not f
        with pytest.raises(ReferenceBlocked):
            cartpole_course.riccati_step(None, None, None, None, None)
    assert old.riccati_step is f and new.riccati_step is f and cartpole_course.riccati_step is f
