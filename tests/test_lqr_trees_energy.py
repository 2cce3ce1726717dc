"""The pole's energy bound (cartpole_course.lqr_trees_energy): the identity it rests on, the dynamic
program's direction and monotonicity, and its input checks."""

import numpy as np
import pytest

from cartpole_course import CartPoleParams, derivatives
from cartpole_course.lqr_trees_energy import energy_reach, pole_energy, tolerance_energies
from cartpole_course.physics import step_unchecked

BLOG = CartPoleParams.blog()


def test_pole_energy_is_plus_and_minus_mgl_at_rest_upright_and_hanging():
    mgl = BLOG.mass_pole * BLOG.gravity * BLOG.length
    assert pole_energy(BLOG, 0.0, 0.0) == pytest.approx(mgl)
    assert pole_energy(BLOG, np.pi, 0.0) == pytest.approx(-mgl)
    w_lo, w_hi = tolerance_energies(BLOG)
    assert w_lo < mgl < w_hi


@pytest.mark.parametrize("params", [BLOG, CartPoleParams()])
def test_only_the_force_changes_the_pole_energy_and_at_the_stated_rate(params):
    rng = np.random.default_rng(0)
    s = np.stack([rng.uniform(-2, 2, 200), rng.uniform(-3, 3, 200), rng.uniform(-np.pi, np.pi, 200),
                  rng.uniform(-8, 8, 200)], axis=-1)
    F = rng.uniform(-10, 10, 200)
    d = derivatives(s, F, params)
    eps = 1e-6
    dW = (pole_energy(params, s[:, 2] + eps * d[:, 2], s[:, 3] + eps * d[:, 3])
          - pole_energy(params, s[:, 2] - eps * d[:, 2], s[:, 3] - eps * d[:, 3])) / (2 * eps)
    expected = -params.polemass_length / params.total_mass * F * s[:, 3] * np.cos(s[:, 2])
    np.testing.assert_allclose(dW, expected, atol=1e-6)


def test_the_pole_step_does_not_depend_on_the_cart():
    rng = np.random.default_rng(1)
    s = np.stack([rng.uniform(-2, 2, 50), rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50), rng.uniform(-8, 8, 50)], -1)
    F = rng.uniform(-1, 1, 50)
    moved = s.copy()
    moved[:, :2] = 0.0
    np.testing.assert_array_equal(step_unchecked(s, F, BLOG)[:, 2:], step_unchecked(moved, F, BLOG)[:, 2:])


def test_zero_steps_give_the_energy_itself():
    r = energy_reach(BLOG, 1.0, 0, n_theta=16, n_theta_dot=12)
    T, O = np.meshgrid(r.theta, r.theta_dot, indexing="ij")
    np.testing.assert_allclose(r.upper, pole_energy(BLOG, T, O))
    np.testing.assert_allclose(r.lower, pole_energy(BLOG, T, O))


def test_more_steps_and_more_force_widen_the_range():
    short = energy_reach(BLOG, 1.0, 5, n_theta=40, n_theta_dot=40)
    long = energy_reach(BLOG, 1.0, 10, n_theta=40, n_theta_dot=40)
    strong = energy_reach(BLOG, 2.0, 10, n_theta=40, n_theta_dot=40)
    assert np.all(long.upper >= short.upper) and np.all(long.lower <= short.lower)
    # away from the grid's edge in speed (|theta_dot| = 14), where a successor off the grid keeps its own energy
    inner = np.abs(long.theta_dot) <= 8
    assert np.all(strong.upper[:, inner] >= long.upper[:, inner] - 1e-12)
    assert np.all(strong.lower[:, inner] <= long.lower[:, inner] + 1e-12)
    assert np.any(strong.upper > long.upper + 1e-3)


def test_the_upper_bound_is_above_what_the_greedy_pump_reaches():
    """The force that raises W fastest, -F_max sign(theta_dot cos theta), reaches no more than the bound."""
    steps = 100
    r = energy_reach(BLOG, 1.0, steps, n_theta=100, n_theta_dot=100)
    rng = np.random.default_rng(2)
    th, om = rng.uniform(-np.pi, np.pi, 300), rng.uniform(-4, 4, 300)
    x = np.stack([0 * th, 0 * th, th, om], axis=-1)
    best = pole_energy(BLOG, th, om)
    for _ in range(steps):
        x = step_unchecked(x, -np.sign(x[:, 3] * np.cos(x[:, 2])), BLOG)
        best = np.maximum(best, pole_energy(BLOG, x[:, 2], x[:, 3]))
    upper, _ = r.bounds(th, om)
    assert np.all(upper >= best - 1e-9)
    # and the pump gets close to it: the bound is not vacuous
    assert np.median(upper - best) < 0.2


def test_out_of_reach_needs_the_tolerance_energies():
    r = energy_reach(BLOG, 1.0, 3, n_theta=60, n_theta_dot=61)  # 0 on both grids
    assert bool(r.out_of_reach(np.pi, 0.0))       # hanging at rest: far too little energy for 3 steps
    assert not bool(r.out_of_reach(0.0, 0.0))     # upright at rest: already there


@pytest.mark.parametrize("kwargs, match", [
    (dict(force_limit=0.0), "force_limit"), (dict(force_limit=-1.0), "force_limit"),
    (dict(steps=-1), "steps"), (dict(n_theta=4), "n_theta"), (dict(omega_max=0.0), "omega_max"),
])
def test_bad_input_gives_a_clear_error(kwargs, match):
    args = dict(params=BLOG, force_limit=1.0, steps=1, n_theta=10, n_theta_dot=10)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        energy_reach(**args)


def test_an_integrator_whose_angle_step_uses_the_force_is_refused():
    with pytest.raises(ValueError, match="integrator"):
        energy_reach(BLOG.replace(integrator="semi-implicit"), 1.0, 1, n_theta=10, n_theta_dot=10)


def test_bounds_refuse_speeds_off_the_grid():
    r = energy_reach(BLOG, 1.0, 0, n_theta=10, n_theta_dot=10, omega_max=5.0)
    with pytest.raises(ValueError, match="theta_dot"):
        r.bounds(0.0, 6.0)
