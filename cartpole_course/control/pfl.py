r"""Partial feedback linearisation of the cart-pole (Spong 1994).

The cart-pole has two coordinates and one force. Both accelerations are affine
in the force, :math:`\ddot x = c_0(s) + c_1(s) F` and
:math:`\ddot\theta = d_0(s) + d_1(s) F`, so one force can make *one* of them
follow any wanted value exactly:

* **collocated** (the actuated coordinate): :math:`F = (u - c_0) / c_1` gives
  :math:`\ddot x = u`. Since :math:`c_1 = 1 / (M - \tfrac34 m_p \cos^2\theta) > 0`
  this works in every state.
* **non-collocated** (the unactuated one): :math:`F = (v - d_0) / d_1` gives
  :math:`\ddot\theta = v`, but :math:`d_1 \propto -\cos\theta` vanishes with the
  pole horizontal, where the cart cannot turn the pole at all ("strong
  inertial coupling" fails).

The coefficients come from the one physics (:func:`cartpole_course.derivatives`
at :math:`F = 0` and :math:`F = 1`), not from a second copy of the equations.
Energy shaping (:mod:`cartpole_course.energy`) is a law for :math:`u` on top of
the collocated linearisation; :func:`pfl_policy` is the non-collocated one,
:math:`v = -k_p \operatorname{wrap}(\theta) - k_d \dot\theta`, which turns the
pole into a damped oscillator about the upright.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import as_state, check_params, positive_real
from ..params import CartPoleParams
from ..system.physics import _derivatives
from ..system.simulate import wrap_angle

__all__ = ["affine_in_force", "collocated_force", "noncollocated_force", "PFLPolicy", "pfl_policy"]


def affine_in_force(state, params: CartPoleParams):
    r"""The coefficients of :math:`\ddot x = c_0 + c_1 F` and :math:`\ddot\theta = d_0 + d_1 F`.

    Parameters
    ----------
    state : array_like, shape (..., 4)
    params : CartPoleParams

    Returns
    -------
    c0, c1, d0, d1 : ndarray, shape (...)
        m/s², m/s² per N, rad/s², rad/s² per N.
    """
    check_params(params)
    s = as_state(state)
    at0 = _derivatives(s, 0.0, params)
    at1 = _derivatives(s, 1.0, params)
    return at0[..., 1], at1[..., 1] - at0[..., 1], at0[..., 3], at1[..., 3] - at0[..., 3]


def collocated_force(state, u, params: CartPoleParams) -> np.ndarray:
    r"""The force (N) that makes the cart accelerate at exactly ``u`` (m/s²): :math:`\ddot x = u`.

    Parameters
    ----------
    state : array_like, shape (..., 4)
    u : float or array_like, shape (...)
        The wanted cart acceleration (m/s²).
    params : CartPoleParams

    Returns
    -------
    ndarray, shape (...)
        :math:`(M - \tfrac34 m_p\cos^2\theta)\,u - m_p\ell\dot\theta^2\sin\theta
        + \tfrac34 m_p g \sin\theta\cos\theta` for Gymnasium's equations.
    """
    c0, c1, _, _ = affine_in_force(state, params)
    return (np.asarray(u, dtype=np.float64) - c0) / c1


def noncollocated_force(state, v, params: CartPoleParams) -> np.ndarray:
    r"""The force (N) that makes the pole accelerate at exactly ``v`` (rad/s²): :math:`\ddot\theta = v`.

    Parameters
    ----------
    state : array_like, shape (..., 4)
    v : float or array_like, shape (...)
        The wanted angular acceleration (rad/s²).
    params : CartPoleParams

    Returns
    -------
    ndarray, shape (...)
        ``inf`` (with the sign of the numerator) or ``nan`` where
        :math:`\cos\theta = 0` exactly, and very large near it: no finite force
        turns a horizontal pole.
    """
    _, _, d0, d1 = affine_in_force(state, params)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (np.asarray(v, dtype=np.float64) - d0) / d1


class PFLPolicy:
    """Batch policy ``states (..., 4) -> forces (...)``; build it with :func:`pfl_policy`."""

    def __init__(self, params, k_p, k_d, lqr_gain, force_limit, switch_angle):
        self.params, self.k_p, self.k_d = params, k_p, k_d
        self.lqr_gain, self.force_limit, self.switch_angle = lqr_gain, force_limit, switch_angle
        self._cos_switch = math.cos(switch_angle)

    def requested_force(self, state):
        """The unclipped non-collocated PFL force (N) (``inf`` where the pole is exactly horizontal)."""
        s = np.asarray(state, dtype=np.float64)
        v = -self.k_p * wrap_angle(s[..., 2]) - self.k_d * s[..., 3]
        return noncollocated_force(s, v, self.params)

    def __call__(self, state):
        s = np.asarray(state, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != 4:
            raise ValueError(f"state must have shape (..., 4), got shape {s.shape}")
        force = np.nan_to_num(self.requested_force(s), nan=0.0, posinf=np.inf, neginf=-np.inf)
        d = s.copy()
        d[..., 2] = wrap_angle(s[..., 2])
        force = np.where(np.cos(s[..., 2]) > self._cos_switch, d @ self.lqr_gain, force)
        return np.clip(force, -self.force_limit, self.force_limit)


def pfl_policy(params: CartPoleParams, k_p=4.0, k_d=2.0, lqr_gain=None, force_limit=1.0,
               switch_angle=0.3) -> PFLPolicy:
    r"""Non-collocated PFL swing-up: :math:`\ddot\theta = -k_p \operatorname{wrap}(\theta) - k_d\dot\theta`, clipped.

    Away from the top the force is :func:`noncollocated_force` for
    :math:`v = -k_p \operatorname{wrap}(\theta) - k_d \dot\theta`, clipped to
    ±``force_limit``; where the wrapped :math:`|\theta| <` ``switch_angle`` it is
    the clipped LQR action, as in :func:`cartpole_course.energy.energy_shaping_policy`.
    The cart's own motion is left to itself (the zero dynamics).

    Parameters
    ----------
    params : CartPoleParams
    k_p : float
        1/s², > 0.
    k_d : float
        1/s, >= 0.
    lqr_gain : array_like, shape (4,)
        Balancing gain, :math:`a = K s`. Required.
    force_limit : float
        N, > 0 (``inf`` for no limit).
    switch_angle : float
        rad, in (0, π).

    Returns
    -------
    PFLPolicy
    """
    check_params(params)
    if lqr_gain is None:
        raise TypeError("lqr_gain is required: a balancing gain of shape (4,) (a = K s)")
    if np.size(lqr_gain) != 4 or not np.all(np.isfinite(np.asarray(lqr_gain, dtype=np.float64))):
        raise ValueError(f"lqr_gain must be 4 finite numbers, got shape {np.shape(lqr_gain)}")
    k = np.asarray(lqr_gain, dtype=np.float64).reshape(4)
    force_limit = positive_real(force_limit, "force_limit", allow=(math.inf,), note="inf for none")
    switch_angle = positive_real(switch_angle, "switch_angle", type_error=TypeError)
    if switch_angle >= math.pi:
        raise ValueError(f"switch_angle must be < pi, got {switch_angle!r}")
    return PFLPolicy(params, positive_real(k_p, "k_p", type_error=TypeError),
                     positive_real(k_d, "k_d", zero=True, type_error=TypeError), k, force_limit, switch_angle)
