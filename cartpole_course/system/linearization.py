r"""Linearisation of the cart-pole about any reference state.

The first-order Taylor expansion of :math:`\dot s = f(s, a)` about
:math:`(s_\mathrm{ref}, a_\mathrm{ref})` is

.. math::

    \dot s \approx f(s_\mathrm{ref}, a_\mathrm{ref})
        + A\,(s - s_\mathrm{ref}) + B\,(a - a_\mathrm{ref}),
    \qquad A = \frac{\partial f}{\partial s}, \quad B = \frac{\partial f}{\partial a},

as in the blog post "Cart Pole with Actuator Limits" (seed ``000``), which calls
:math:`A` and :math:`B` the Jacobians :math:`J_s` and :math:`J_a`. The Jacobians
are exact: sympy differentiates the Lagrangian dynamics of
:mod:`cartpole_course.symbolic` and the result is lambdified once (numpy
backend), not approximated by finite differences.
"""

from __future__ import annotations

import numpy as np

from . import symbolic
from .._validate import as_force, as_state, check_params
from ..params import CartPoleParams

__all__ = ["linearize", "linearize_upright"]


def _numeric_model():
    # as_numpy_function caches the lambdified expressions, so this is cheap
    # after the first call.
    A, B = symbolic.jacobians()
    return (symbolic.as_numpy_function(symbolic.state_derivative()),
            symbolic.as_numpy_function(A), symbolic.as_numpy_function(B))


def linearize(params: CartPoleParams, state_ref, force_ref=0.0):
    r"""Linearise the continuous-time dynamics about a reference state and force.

    Parameters
    ----------
    params : CartPoleParams
        Physical parameters (g, m_c, m_p, ℓ; ℓ is pivot to centre of mass).
    state_ref : array_like, shape (4,)
        :math:`s_\mathrm{ref}` = ``[x (m), x_dot (m/s), theta (rad, 0 = upright),
        theta_dot (rad/s)]``; finite.
    force_ref : float, optional
        :math:`a_\mathrm{ref}`, the reference force on the cart (N); finite.
        The blog always uses 0.

    Returns
    -------
    f0 : ndarray, shape (4,)
        :math:`f(s_\mathrm{ref}, a_\mathrm{ref})` = ``[x_dot, x_ddot, theta_dot,
        theta_ddot]`` (m/s, m/s², rad/s, rad/s²).
    A : ndarray, shape (4, 4)
        :math:`\partial f / \partial s` at the reference (1/s and 1/s² entries).
    B : ndarray, shape (4, 1)
        :math:`\partial f / \partial a` at the reference (per newton).

    Raises
    ------
    TypeError
        If ``params`` is not a :class:`CartPoleParams` or an argument is not numeric.
    ValueError
        If ``state_ref`` does not have shape (4,), or an argument is NaN or inf.

    Notes
    -----
    .. math::

        \dot s \approx f_0 + A\,(s - s_\mathrm{ref}) + B\,(a - a_\mathrm{ref})

    The blog's example (seed ``000``), with ``CartPoleParams.blog()`` and
    :math:`s_\mathrm{ref} = [1.0, 0.3, 0.5, 0.7]`, gives
    ``f0 = [0.300, -0.274, 0.700, 3.704]``.

    Examples
    --------
    >>> f0, A, B = linearize(CartPoleParams.blog(), [1.0, 0.3, 0.5, 0.7])
    >>> np.round(f0, 3)
    array([ 0.3  , -0.274,  0.7  ,  3.704])
    >>> np.round(B.ravel(), 3)
    array([ 0.   ,  0.959,  0.   , -0.632])
    """
    check_params(params)
    s = as_state(state_ref, name="state_ref")
    if s.shape != (4,):
        raise ValueError(f"state_ref must have shape (4,) (one reference state), got shape {s.shape}")
    a = as_force(force_ref, s.shape, name="force_ref")
    if a.shape != ():
        raise ValueError(f"force_ref must be a scalar (N), got shape {a.shape}")
    f_fn, A_fn, B_fn = _numeric_model()
    f0 = f_fn(s, a, params).reshape(4)
    return f0, A_fn(s, a, params), B_fn(s, a, params)


def linearize_upright(params: CartPoleParams):
    r"""``(A, B)`` of :func:`linearize` at the upright equilibrium s = 0, F = 0.

    Parameters
    ----------
    params : CartPoleParams

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 1)

    Notes
    -----
    Here :math:`f_0 = 0` and, with :math:`M = m_c + m_p` (the blog's closed
    form, seed ``000``),

    .. math::

        A = \begin{bmatrix} 0 & 1 & 0 & 0\\ 0 & 0 & \frac{-m_p g}{\frac43 M - m_p} & 0\\
            0 & 0 & 0 & 1\\ 0 & 0 & \frac{M g}{\ell(\frac43 M - m_p)} & 0\end{bmatrix},
        \qquad
        B = \begin{bmatrix} 0 \\ \frac{4/3}{\frac43 M - m_p} \\ 0 \\
            -\frac{1}{\ell(\frac43 M - m_p)}\end{bmatrix}.
    """
    _, A, B = linearize(params, np.zeros(4), 0.0)
    return A, B
