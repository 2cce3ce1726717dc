"""CartPoleParams: Gymnasium's defaults, the blog's robot, validation."""

import dataclasses
import math

import pytest
from gymnasium.envs.classic_control.cartpole import CartPoleEnv as GymCartPole

from cartpole_course import INTEGRATORS, CartPoleParams


def test_defaults_are_gymnasiums():
    gym, p = GymCartPole(), CartPoleParams()
    assert p.gravity == gym.gravity
    assert p.mass_cart == gym.masscart
    assert p.mass_pole == gym.masspole
    assert p.length == gym.length
    assert p.force_mag == gym.force_mag
    assert p.dt == gym.tau
    assert p.x_threshold == gym.x_threshold
    assert p.theta_threshold == gym.theta_threshold_radians
    assert p.integrator == gym.kinematics_integrator
    assert p.total_mass == gym.total_mass
    assert p.polemass_length == gym.polemass_length


def test_integrators():
    assert set(INTEGRATORS) == {"euler", "semi-implicit", "rk4"}
    for name in INTEGRATORS:
        assert CartPoleParams(integrator=name).integrator == name


def test_blog_robot():
    blog = CartPoleParams.blog()
    assert blog.length == 1.0
    assert blog.replace(length=0.5) == CartPoleParams()
    assert CartPoleParams.blog(dt=0.01).dt == 0.01
    assert CartPoleParams.blog(dt=0.01).length == 1.0


def test_frozen_and_hashable():
    p = CartPoleParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.length = 1.0
    assert hash(p) == hash(CartPoleParams())


def test_replace_returns_validated_copy():
    p = CartPoleParams()
    q = p.replace(mass_pole=0.2)
    assert q.mass_pole == 0.2 and p.mass_pole == 0.1
    with pytest.raises(ValueError, match=r"CartPoleParams\.mass_pole must be finite and > 0"):
        p.replace(mass_pole=-0.2)


def test_ints_become_floats():
    p = CartPoleParams(mass_cart=2)
    assert isinstance(p.mass_cart, float) and p.mass_cart == 2.0


@pytest.mark.parametrize(
    "field, value",
    [
        ("mass_cart", -1.0),
        ("mass_pole", 0.0),
        ("length", 0.0),
        ("dt", 0.0),
        ("dt", -0.02),
        ("gravity", math.nan),
        ("force_mag", math.inf),
        ("x_threshold", -2.4),
        ("theta_threshold", 0),
    ],
)
def test_bad_value_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"CartPoleParams\.{field} must be finite and > 0"):
        CartPoleParams(**{field: value})


@pytest.mark.parametrize(
    "field, value",
    [("length", True), ("mass_cart", "1.0"), ("gravity", None), ("dt", [0.02])],
)
def test_bad_type_names_the_field(field, value):
    with pytest.raises(TypeError, match=rf"CartPoleParams\.{field} must be a real number"):
        CartPoleParams(**{field: value})


@pytest.mark.parametrize("integrator", ["RK4", "implicit", "", None])
def test_unknown_integrator(integrator):
    with pytest.raises(ValueError, match=r"CartPoleParams\.integrator must be one of"):
        CartPoleParams(integrator=integrator)
