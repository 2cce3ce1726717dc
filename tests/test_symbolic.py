"""Tests of cartpole_course.symbolic: the Lagrangian derivation."""

import numpy as np
import pytest
import sympy as sp

from cartpole_course import CartPoleParams, derivatives, symbolic as S


def test_lagrangian_gives_gymnasium_closed_form():
    for ours, gym in zip(S.equations_of_motion(), S.gymnasium_closed_form()):
        assert sp.simplify(ours - gym) == 0
    assert S.difference_from_gymnasium() == (0, 0)


def test_energies_of_uniform_rod():
    assert sp.simplify(S.pole_moment_of_inertia() - S.m_p * S.ell**2 / 3) == 0
    expected_T = (
        (S.m_c + S.m_p) * S.x_dot**2 / 2
        + S.m_p * S.ell * S.x_dot * S.theta_dot * sp.cos(S.theta)
        + sp.Rational(2, 3) * S.m_p * S.ell**2 * S.theta_dot**2
    )
    assert sp.simplify(S.kinetic_energy() - expected_T) == 0
    assert sp.simplify(S.potential_energy() - S.m_p * S.g * S.ell * sp.cos(S.theta)) == 0
    assert sp.simplify(S.lagrangian() - (S.kinetic_energy() - S.potential_energy())) == 0
    parts = (S.cart_kinetic_energy() + S.pole_translational_kinetic_energy()
             + S.pole_rotational_kinetic_energy())
    assert sp.simplify(parts - S.kinetic_energy()) == 0


def test_euler_lagrange_equations_are_linear_in_accelerations():
    for eq in S.euler_lagrange_equations():
        assert isinstance(eq, sp.Equality)
        poly = sp.Poly(eq.lhs - eq.rhs, S.x_ddot, S.theta_ddot)
        assert poly.total_degree() == 1


def test_total_time_derivative_chain_rule():
    expr = S.x * sp.sin(S.theta)
    expected = S.x_dot * sp.sin(S.theta) + S.x * sp.cos(S.theta) * S.theta_dot
    assert sp.simplify(S.total_time_derivative(expr) - expected) == 0


@pytest.mark.parametrize("form", ["lagrangian", "gymnasium"])
@pytest.mark.parametrize("params", [CartPoleParams(), CartPoleParams.blog()])
def test_lambdified_f_matches_derivatives(form, params):
    rng = np.random.default_rng(20240601)
    states = rng.uniform([-2, -3, -np.pi, -5], [2, 3, np.pi, 5], size=(200, 4))
    forces = rng.uniform(-10, 10, size=200)
    f = S.as_numpy_function(S.state_derivative(form))
    got = f(states, forces, params)[..., 0]
    np.testing.assert_allclose(got, derivatives(states, forces, params), rtol=1e-12, atol=1e-12)


def test_upright_jacobians_equal_blog_closed_form():
    for ours, blog in zip(S.upright_jacobians(), S.blog_upright_jacobians()):
        assert sp.simplify(ours - blog) == sp.zeros(*ours.shape)


def test_jacobian_shapes():
    A, B = S.jacobians()
    assert A.shape == (4, 4) and B.shape == (4, 1)
    assert S.state_derivative().shape == (4, 1)


def test_latex_helpers_return_strings():
    d = S.latex_derivation()
    assert {"lagrangian", "x_ddot", "theta_ddot", "A_upright"} <= set(d)
    assert all(isinstance(v, str) and v for v in d.values())
    assert r"\dot{x}" in S.to_latex(S.cart_kinetic_energy())


def test_as_numpy_function_scalar_and_batch():
    energy = S.as_numpy_function(S.kinetic_energy())
    assert energy([0.0, 1.0, 0.0, 0.0]) == pytest.approx(0.55)
    assert energy(np.zeros((3, 2, 4))).shape == (3, 2)


def test_bad_inputs():
    with pytest.raises(ValueError, match="form must be one of"):
        S.state_derivative("lagrange")
    with pytest.raises(TypeError, match="expr must be a sympy expression"):
        S.to_latex("x + 1")
    with pytest.raises(ValueError, match="not state, F or parameters"):
        S.as_numpy_function(sp.Symbol("q") + S.x)
    f = S.as_numpy_function(S.kinetic_energy())
    with pytest.raises(ValueError, match=r"state must have shape \(\.\.\., 4\)"):
        f([0.0, 1.0])
    with pytest.raises(TypeError, match="params must be a CartPoleParams"):
        f([0.0, 1.0, 0.0, 0.0], 0.0, {"length": 1.0})


def test_equations_of_motion_from_the_disk_cache_are_the_derived_ones(tmp_path, monkeypatch):
    monkeypatch.setenv("CARTPOLE_COURSE_CACHE", str(tmp_path))
    derived = S.derive_equations_of_motion()
    S._write_cached("equations_of_motion", derived)
    files = list(tmp_path.glob("equations_of_motion-*.srepr"))
    assert len(files) == 1  # keyed by this source and sympy's version
    assert S._read_cached("equations_of_motion") == derived  # structurally identical, not just equal
    files[0].write_text("not sympy (")  # a damaged file is ignored: derive again
    assert S._read_cached("equations_of_motion") is None


def test_equations_of_motion_work_without_a_writable_cache(tmp_path, monkeypatch):
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("CARTPOLE_COURSE_CACHE", str(blocked / "cache"))  # cannot be created
    S._write_cached("equations_of_motion", S.derive_equations_of_motion())  # no error
    assert S._read_cached("equations_of_motion") is None
