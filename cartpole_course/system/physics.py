"""The one implementation of the cart-pole's physics.

Every simulator, environment, search and basin map in the course calls
:func:`derivatives`; :func:`step` integrates it. Both work on arrays of any
leading (batch) shape.
"""

from __future__ import annotations

import numpy as np

from .._validate import as_force, as_state, check_params
from ..params import CartPoleParams

__all__ = ["derivatives", "step", "step_unchecked"]

_DEFAULT = CartPoleParams()


def _derivatives(state: np.ndarray, force, p: CartPoleParams) -> np.ndarray:
    # The operations and their order are Gymnasium's, so that `step` is
    # bit-for-bit `CartPole-v1`; do not "simplify" them.
    theta = state[..., 2]
    theta_dot = state[..., 3]
    costheta = np.cos(theta)
    sintheta = np.sin(theta)
    temp = (force + p.polemass_length * np.square(theta_dot) * sintheta) / p.total_mass
    thetaacc = (p.gravity * sintheta - costheta * temp) / (
        p.length * (4.0 / 3.0 - p.mass_pole * np.square(costheta) / p.total_mass)
    )
    xacc = temp - p.polemass_length * thetaacc * costheta / p.total_mass
    out = np.empty(np.shape(thetaacc) + (4,))
    out[..., 0] = state[..., 1]
    out[..., 1] = xacc
    out[..., 2] = theta_dot
    out[..., 3] = thetaacc
    return out


def derivatives(state, force, params: CartPoleParams = _DEFAULT) -> np.ndarray:
    r"""Time derivative of the cart-pole state.

    Parameters
    ----------
    state : array_like, shape (..., 4)
        ``[x (m), x_dot (m/s), theta (rad, 0 = upright), theta_dot (rad/s)]``.
        Positive θ leans the pole towards +x, as in Gymnasium.
    force : float or array_like, shape (...)
        Horizontal force on the cart (N), positive towards +x. A shape (..., 1)
        is accepted too.
    params : CartPoleParams
        Physical parameters.

    Returns
    -------
    ndarray, shape (..., 4)
        ``[x_dot, x_ddot, theta_dot, theta_ddot]``.

    Notes
    -----
    The equations of Barto, Sutton and Anderson (1983) as Gymnasium writes them
    (derived from the Lagrangian in :mod:`cartpole_course.symbolic`):

    .. math::

        \zeta = \frac{F + m_p \ell \dot\theta^2 \sin\theta}{m_c + m_p}, \qquad
        \ddot\theta = \frac{g \sin\theta - \zeta\cos\theta}
                          {\ell\left(\frac43 - \frac{m_p\cos^2\theta}{m_c + m_p}\right)},
        \qquad
        \ddot x = \zeta - \frac{m_p \ell \ddot\theta \cos\theta}{m_c + m_p}.
    """
    check_params(params)
    s = as_state(state)
    f = as_force(force, s.shape)
    return _derivatives(s, f, params)


def step_unchecked(s: np.ndarray, f, p: CartPoleParams) -> np.ndarray:
    """:func:`step` without its input checks: the kernel that simulators and environments call.

    The caller promises what :func:`step` would check: ``s`` is a float64 array
    of shape (..., 4), ``f`` a float or float64 array of the batch shape (or
    broadcastable to it), ``p`` a :class:`CartPoleParams`. Benchmarks and the
    environments use it in their inner loops; everything else should call
    :func:`step`.
    """
    dt = p.dt
    if p.integrator == "euler":
        return s + dt * _derivatives(s, f, p)
    if p.integrator == "semi-implicit":
        d = _derivatives(s, f, p)
        x_dot = s[..., 1] + dt * d[..., 1]
        theta_dot = s[..., 3] + dt * d[..., 3]
        x = s[..., 0] + dt * x_dot
        theta = s[..., 2] + dt * theta_dot
        return np.stack((x, x_dot, theta, theta_dot), axis=-1)
    # classical fourth-order Runge-Kutta, force held constant over the step
    k1 = _derivatives(s, f, p)
    k2 = _derivatives(s + 0.5 * dt * k1, f, p)
    k3 = _derivatives(s + 0.5 * dt * k2, f, p)
    k4 = _derivatives(s + dt * k3, f, p)
    return s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def step(state, force, params: CartPoleParams = _DEFAULT) -> np.ndarray:
    """Advance the state by one time step ``params.dt`` with ``params.integrator``.

    With the default parameters this is bit-for-bit one step of Gymnasium's
    ``CartPole-v1`` (``force = ±10``), for its ``"euler"`` and
    ``"semi-implicit"`` integrators.

    Parameters
    ----------
    state : array_like, shape (..., 4)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
    force : float or array_like, shape (...)
        Force on the cart (N), held constant over the step (zero-order hold).
    params : CartPoleParams

    Returns
    -------
    ndarray, shape (..., 4)
        The next state.
    """
    check_params(params)
    s = as_state(state)
    f = as_force(force, s.shape)
    return step_unchecked(s, f, params)
