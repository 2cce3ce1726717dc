"""Tests of cartpole_course.mpc: the constrained LQR QP and the receding-horizon controller."""

import numpy as np
import pytest

pytest.importorskip("cvxpy")

from cartpole_course import CartPoleParams, simulate  # noqa: E402
from cartpole_course.lqr import finite_horizon_lqr, upright_discrete_system  # noqa: E402
from cartpole_course.mpc import (  # noqa: E402
    MPCController,
    MPCInfeasibleError,
    solve_constrained_lqr,
)

PARAMS = CartPoleParams.blog()
TS, TA = upright_discrete_system(PARAMS)
RS = np.diag([-5.0, -1.0, -5.0, -1.0])
RA = -1.0
N = 50


def riccati_plan(s0, horizon, ts=TS, ta=TA, gamma=1.0):
    """Unconstrained plan from the time-varying finite-horizon gains (the reference)."""
    g = np.sqrt(gamma)
    gains, _ = finite_horizon_lqr(g * ts, g * ta, RS, RA, horizon, return_sequence=True)
    s, actions = np.asarray(s0, float), []
    for k in range(horizon):
        a = float(gains[k][0] @ s)
        actions.append(a)
        s = ts @ s + ta[:, 0] * a
    return np.array(actions)


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
@pytest.mark.parametrize("solver", ["CLARABEL", "OSQP"])
def test_unconstrained_qp_equals_riccati(formulation, solver):
    s0 = np.array([0.3, -0.2, 0.05, 0.1])
    sol = solve_constrained_lqr(TS, TA, RS, RA, s0, N, None, solver=solver, formulation=formulation)
    np.testing.assert_allclose(sol.actions, riccati_plan(s0, N), atol=1e-6)
    assert sol.states.shape == (N + 1, 4) and sol.actions.shape == (N,)
    assert sol.status in ("optimal", "optimal_inaccurate") and sol.reward < 0


def test_discounted_unconstrained_matches_discounted_riccati():
    s0 = np.array([0.1, 0.0, 0.02, 0.0])
    sol = solve_constrained_lqr(TS, TA, RS, RA, s0, 30, None, gamma=0.9)
    np.testing.assert_allclose(sol.actions, riccati_plan(s0, 30, gamma=0.9), atol=1e-6)


def test_first_action_is_finite_horizon_gain_when_limit_inactive():
    s0 = np.array([0.01, 0.0, 0.005, 0.0])
    K = finite_horizon_lqr(TS, TA, RS, RA, N)[0]
    sol = solve_constrained_lqr(TS, TA, RS, RA, s0, N, 1.0)
    assert np.max(np.abs(sol.actions)) < 1.0  # inactive
    assert sol.actions[0] == pytest.approx(K @ s0, abs=1e-7)
    assert sol.actions[-1] == pytest.approx(0.0, abs=1e-7)  # last action moves only s_N


def test_constrained_solution_respects_limit_and_saturates():
    s0 = np.array([0.0, 0.0, 0.15, 0.0])
    sol = solve_constrained_lqr(TS, TA, RS, RA, s0, 200, 1.0)
    assert np.max(np.abs(sol.actions)) <= 1.0 + 1e-6
    assert abs(sol.actions[0]) == pytest.approx(1.0, abs=1e-5)  # LQR would ask for ~6.5 N
    np.testing.assert_allclose(sol.states[1], TS @ s0 + TA[:, 0] * sol.actions[0])


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_controller_problem_is_dpp(formulation):
    c = MPCController(TS, TA, RS, RA, N, 1.0, formulation=formulation)
    assert c.problem.is_dpp()


def test_controller_matches_lqr_near_target_with_and_without_shortcut():
    rng = np.random.default_rng(4)
    states = rng.normal(scale=[0.02, 0.02, 0.005, 0.01], size=(5, 4))
    fast = MPCController(TS, TA, RS, RA, N, 1.0)
    slow = MPCController(TS, TA, RS, RA, N, 1.0, shortcut=False)
    K = finite_horizon_lqr(TS, TA, RS, RA, N)[0]
    np.testing.assert_allclose(fast(states), states @ K, atol=1e-12)
    np.testing.assert_allclose(slow(states), states @ K, atol=1e-6)
    assert fast.n_shortcut == 5 and fast.solve_times == []
    assert len(slow.solve_times) == 5 and slow.n_shortcut == 0


def test_controller_step_respects_limit_and_backends_agree():
    s = np.array([0.5, 0.3, 0.12, -0.1])
    results = []
    for backend in ("cvxpy", "osqp"):
        c = MPCController(TS, TA, RS, RA, N, 1.0, backend=backend, shortcut=False)
        a = c(s)
        assert isinstance(a, float) and abs(a) <= 1.0
        assert np.max(np.abs(c.last_plan.actions)) <= 1.0 + 1e-6
        results.append(c.last_plan.actions)
    np.testing.assert_allclose(results[0], results[1], atol=1e-5)


def test_terminal_lqr_reward_gives_infinite_horizon_gain():
    K_inf = finite_horizon_lqr(TS, TA, RS, RA, 3000)[0]
    c = MPCController(TS, TA, RS, RA, 20, 1.0, terminal_reward="lqr")
    np.testing.assert_allclose(c.gain, K_inf, rtol=1e-6)
    s = np.array([0.01, 0.0, 0.004, 0.0])
    slow = MPCController(TS, TA, RS, RA, 20, 1.0, terminal_reward="lqr", shortcut=False)
    assert slow(s) == pytest.approx(float(K_inf @ s), abs=1e-6)


def test_controller_runs_in_simulate_within_limit():
    c = MPCController(TS, TA, RS, RA, N, 1.0, terminal_reward="lqr")
    r = simulate(c, np.array([0.0, 0.0, 0.03, 0.0]), 100, PARAMS, force_limit=1.0)
    assert np.max(np.abs(r.forces)) <= 1.0
    assert not r.left_track
    assert abs(r.states[-1, 2]) < abs(r.states[0, 2])


def test_infeasible_state_limits_raise_or_fall_back():
    s = np.array([1.9, 2.0, 0.0, 0.0])  # 2 m/s towards a wall 0.1 m away: cannot stop
    limit = [2.0, np.inf, np.inf, np.inf]
    with pytest.raises(MPCInfeasibleError, match="infeasible") as err:
        solve_constrained_lqr(TS, TA, RS, RA, s, N, 1.0, state_limit=limit)
    assert err.value.status == "infeasible" and np.allclose(err.value.state, s)
    strict = MPCController(TS, TA, RS, RA, N, 1.0, state_limit=limit)
    with pytest.raises(MPCInfeasibleError, match="infeasible"):
        strict(s)
    lenient = MPCController(TS, TA, RS, RA, N, 1.0, state_limit=limit, on_infeasible="clip")
    a = lenient(s)
    assert a == pytest.approx(float(np.clip(lenient.gain @ s, -1, 1))) and lenient.n_fallback == 1
    direct = MPCController(TS, TA, RS, RA, N, 1.0, state_limit=limit, backend="osqp")
    with pytest.raises(MPCInfeasibleError):
        direct(s)


def test_affine_five_state_model_appends_the_constant():
    ts5, ta5 = np.eye(5), np.zeros((5, 1))
    ts5[:4, :4], ta5[:4] = TS, TA
    rs5 = np.zeros((5, 5))
    rs5[:4, :4] = RS
    c = MPCController(ts5, ta5, rs5, RA, 10, 1.0)
    s = np.array([0.01, 0.0, 0.002, 0.0])
    assert c(s) == pytest.approx(MPCController(TS, TA, RS, RA, 10, 1.0)(s), abs=1e-10)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(Rs=-RS), ValueError, "Rs must be negative semidefinite"),
        (dict(Ra=1.0), ValueError, "Ra must be negative definite"),
        (dict(Ta=np.zeros((3, 1))), ValueError, "Incompatible dimensions of Ta"),
        (dict(Ta=np.zeros((4, 2))), ValueError, "Ta must have shape"),
        (dict(Ts=np.zeros((4, 3))), ValueError, "Ts must be a square"),
        (dict(horizon=0), ValueError, "horizon must be >= 1"),
        (dict(horizon=2.5), TypeError, "horizon must be an integer"),
        (dict(force_limit=-1.0), ValueError, "force_limit must be finite and > 0"),
        (dict(force_limit="1"), TypeError, "force_limit must be a number"),
        (dict(gamma=1.5), ValueError, "gamma must be in"),
        (dict(solver="ECOS_NOPE"), ValueError, "solver must be one of"),
        (dict(formulation="dense"), ValueError, "formulation must be"),
        (dict(state_limit=[1.0, 2.0]), ValueError, "state_limit must have shape"),
        (dict(terminal_reward=np.eye(4)), ValueError, "terminal_reward must be negative semidefinite"),
    ],
)
def test_bad_inputs_name_the_argument(kwargs, exc, match):
    args = dict(Ts=TS, Ta=TA, Rs=RS, Ra=RA, horizon=N, force_limit=1.0)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        MPCController(**args)


def test_bad_state_and_options():
    c = MPCController(TS, TA, RS, RA, 10, 1.0)
    with pytest.raises(ValueError, match=r"state must have shape \(\.\.\., 4\)"):
        c(np.zeros(3))
    with pytest.raises(ValueError, match="state must be finite"):
        c(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="on_infeasible"):
        MPCController(TS, TA, RS, RA, 10, 1.0, on_infeasible="ignore")
    with pytest.raises(ValueError, match="backend"):
        MPCController(TS, TA, RS, RA, 10, 1.0, backend="acados")
    with pytest.raises(TypeError, match="force_limit is required"):
        MPCController(TS, TA, RS, RA, 10, None)
    with pytest.raises(ValueError, match="s0"):
        solve_constrained_lqr(TS, TA, RS, RA, np.zeros(5), 10, 1.0)
