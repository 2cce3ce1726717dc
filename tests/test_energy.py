"""Tests of cartpole_course.energy: energy-shaping swing-up with an LQR catch."""

import numpy as np
import pytest

from cartpole_course import CartPoleParams, derivatives, simulate, wrap_angle
from cartpole_course.energy import energy_shaping_policy, pendulum_energy
from cartpole_course.lqr import finite_horizon_lqr, upright_discrete_system

PARAMS = CartPoleParams.blog()
TS, TA = upright_discrete_system(PARAMS)
K = finite_horizon_lqr(TS, TA, np.diag([-5.0, -1.0, -5.0, -1.0]), -1.0, 2000)[0]
MGL = PARAMS.mass_pole * PARAMS.gravity * PARAMS.length


def test_pendulum_energy_levels():
    e = pendulum_energy([[0, 0, 0, 0], [0, 0, np.pi, 0], [3.0, 1.0, 2 * np.pi, 0]], PARAMS)
    np.testing.assert_allclose(e, [0.0, -2 * MGL, 0.0], atol=1e-15)
    inertia = 4 / 3 * PARAMS.mass_pole * PARAMS.length**2
    assert pendulum_energy([0, 0, 0, 2.0], PARAMS) == pytest.approx(0.5 * inertia * 4.0)


def test_energy_rises_where_the_energy_law_acts():
    rng = np.random.default_rng(7)
    s = np.zeros((200, 4))
    s[:, 2] = rng.uniform(0.6, 2 * np.pi - 0.6, 200)  # away from the LQR region
    s[:, 3] = rng.uniform(-2.0, 2.0, 200)
    policy = energy_shaping_policy(PARAMS, lqr_gain=K, k_position=0.0, k_velocity=0.0)
    below = pendulum_energy(s, PARAMS) < 0
    d = derivatives(s, policy(s), PARAMS)
    inertia = 4 / 3 * PARAMS.mass_pole * PARAMS.length**2
    e_dot = inertia * s[:, 3] * d[:, 3] - MGL * np.sin(s[:, 2]) * s[:, 3]
    assert (e_dot[below] >= -1e-12).all()


def test_lqr_takes_over_inside_the_switch_angle():
    policy = energy_shaping_policy(PARAMS, lqr_gain=K, force_limit=100.0, switch_angle=0.3)
    s = np.array([[0.1, 0.0, 0.2, 0.1], [0.1, 0.0, 0.2 + 2 * np.pi, 0.1]])
    np.testing.assert_allclose(policy(s), [K @ s[0]] * 2)
    assert policy.in_lqr_region(s).all() and not policy.in_lqr_region(np.array([0, 0, 0.4, 0])).any()


def test_swing_up_from_the_bottom_within_the_track_and_limit():
    policy = energy_shaping_policy(PARAMS, lqr_gain=K, force_limit=1.0)
    r = simulate(policy, np.array([0.0, 0.0, np.pi, 0.0]), 1250, PARAMS, force_limit=1.0)  # 25 s
    assert not r.left_track  # ±2.4 m, the default track
    assert np.max(np.abs(r.forces)) <= 1.0
    upright = np.abs(wrap_angle(r.states[:, 2])) < 0.05
    hold_from = np.flatnonzero(~upright)[-1] + 1
    assert hold_from * PARAMS.dt < 20.0  # reaches the top and stays, within 20 s
    assert np.all(np.abs(r.states[-100:, [0, 1, 3]]) < 0.05)


def test_batched_policy_shapes():
    policy = energy_shaping_policy(PARAMS, lqr_gain=K)
    assert policy(np.zeros((3, 5, 4))).shape == (3, 5)
    assert np.ndim(policy(np.array([0.0, 0.0, np.pi, 0.0]))) == 0
    with pytest.raises(ValueError, match=r"state must have shape \(\.\.\., 4\)"):
        policy(np.zeros(3))


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(lqr_gain=None), TypeError, "lqr_gain is required"),
        (dict(lqr_gain=[1.0, 2.0]), ValueError, "lqr_gain must be 4 finite numbers"),
        (dict(k_energy=0.0), ValueError, "k_energy must be finite and > 0"),
        (dict(force_limit=-1.0), ValueError, "force_limit must be finite and > 0"),
        (dict(switch_angle=4.0), ValueError, "switch_angle must be < pi"),
        (dict(k_position=-1.0), ValueError, "k_position must be finite and >= 0"),
        (dict(kick="big"), TypeError, "kick must be a number"),
        (dict(params=None), TypeError, "params must be a CartPoleParams"),
    ],
)
def test_bad_inputs(kwargs, exc, match):
    args = dict(params=PARAMS, lqr_gain=K)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        energy_shaping_policy(**args)
