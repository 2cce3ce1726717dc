r"""Time-varying LQR along a trajectory, on its affine linearisations, and the goal LQR.

An LQR-tree (Tedrake 2009) stabilises every planned trajectory
:math:`(\bar s_k, \bar a_k)_{k=0}^{T}` with a time-varying linear feedback.
About each nominal point the Euler step :math:`s' = s + \Delta t f(s, a)` is
affine in the deviation :math:`z = s - \bar s_k` and :math:`v = a - \bar a_k`:

.. math::

    z_{k+1} \approx A_k z_k + B_k v_k + c_k, \qquad
    A_k = I + \Delta t \frac{\partial f}{\partial s}, \quad
    B_k = \Delta t \frac{\partial f}{\partial a}, \quad
    c_k = \mathrm{step}(\bar s_k, \bar a_k) - \bar s_{k+1},

with :math:`c_k = 0` for a trajectory simulated with the same step, and
:math:`c_k \ne 0` for one that is only approximately feasible. As in the
swing-up chapter, a constant fifth state 1 makes the system linear,
:math:`[z; 1]_{k+1} = T_s [z; 1]_k + T_a v_k` with
:math:`T_s = \begin{bmatrix} A_k & c_k \\ 0 & 1 \end{bmatrix}`,
:math:`T_a = \begin{bmatrix} B_k \\ 0 \end{bmatrix}`, and the finite-horizon
Riccati recursion (:func:`cartpole_course.lqr.riccati_step`, reward form
:math:`R_s = -\mathrm{diag}(Q, 0)`, :math:`R_a = -R`) runs backwards from the
cost-to-go of the node the trajectory connects to:

.. math::

    V_T(z) = (z + e)^\top S_p (z + e), \qquad e = \bar s_T - \bar s_p ,

which is quadratic in :math:`[z; 1]`. The gains come out as
:math:`v_k = K_k z_k + k_k` (the last entry of the 5-vector gain is the
constant :math:`k_k`, nonzero only when :math:`e \ne 0` or :math:`c_k \ne 0`),
and :math:`S_k`, the quadratic part of the cost-to-go, defines the funnel
:math:`\{s : (s - \bar s_k)^\top S_k (s - \bar s_k) \le \rho_k\}`.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..control import lqr
from .._validate import as_matrix, as_state, check_params, positive_real
from .plan import euler_jacobians
from ..params import CartPoleParams
from ..system.physics import step_unchecked
from ..system.simulate import wrap_angle

__all__ = ["TVLQR", "goal_lqr", "affine_systems", "tvlqr"]


@dataclass(frozen=True)
class TVLQR:
    """A time-varying LQR along a trajectory of T steps.

    Attributes
    ----------
    K : ndarray, shape (T, 4)
        Feedback gains (N per state unit), reward convention: :math:`a = \\bar a_k + K_k z + k_k`.
    k : ndarray, shape (T,)
        Constant terms (N) from the affine parts.
    S : ndarray, shape (T + 1, 4, 4)
        Quadratic part of the cost-to-go at each node (``S[T]`` is the parent's).
    """

    K: np.ndarray
    k: np.ndarray
    S: np.ndarray


def _weights(Q, R):
    Q = as_matrix(np.diag(np.asarray(Q, dtype=np.float64)) if np.ndim(Q) == 1 else Q, (4, 4), "Q")
    if not np.allclose(Q, Q.T) or np.min(np.linalg.eigvalsh(Q)) < 0:
        raise ValueError("Q must be symmetric positive semidefinite")
    return Q, positive_real(R, "R")


def goal_lqr(params: CartPoleParams, Q, R):
    r"""The discrete LQR that balances the pole at the goal (upright, cart at the centre).

    Parameters
    ----------
    params : CartPoleParams
    Q : array_like, shape (4,) or (4, 4)
        State weights (cost form, per step), positive semidefinite.
    R : float
        Force weight (per step, per N²), > 0.

    Returns
    -------
    K : ndarray, shape (4,)
        Gain in the convention :math:`a = K s` (``-control.dlqr(...)[0]``).
    S : ndarray, shape (4, 4)
        The solution of the discrete algebraic Riccati equation, the cost-to-go
        :math:`s^\top S s` of the goal.
    """
    check_params(params)
    Q, R = _weights(Q, R)
    Ts, Ta = lqr.upright_discrete_system(params)
    K, S, _ = control.dlqr(Ts, Ta, Q, np.array([[R]]))
    return -np.asarray(K)[0], np.asarray(S)


def affine_systems(params: CartPoleParams, states, forces):
    """The 5-state deviation systems ``(Ts (T, 5, 5), Ta (T, 5, 1))`` along a trajectory.

    Parameters
    ----------
    params : CartPoleParams
    states : array_like, shape (T + 1, 4)
        Nominal states.
    forces : array_like, shape (T,)
        Nominal forces (N).

    Returns
    -------
    Ts : ndarray, shape (T, 5, 5)
    Ta : ndarray, shape (T, 5, 1)
        See the module docstring; the affine column is ``step(s_k, a_k) - s_{k+1}``
        (angle wrapped).
    """
    check_params(params)
    xs = as_state(states, name="states")
    us = np.asarray(forces, dtype=np.float64)
    if xs.ndim != 2 or us.shape != (xs.shape[0] - 1,):
        raise ValueError(f"states must have shape (T + 1, 4) and forces (T,), got {xs.shape} and {us.shape}")
    Ad, Bd = euler_jacobians(params, xs[:-1], us)
    c = step_unchecked(xs[:-1], us, params) - xs[1:]
    c[:, 2] = wrap_angle(c[:, 2])
    T = len(us)
    Ts = np.zeros((T, 5, 5))
    Ts[:, :4, :4], Ts[:, :4, 4], Ts[:, 4, 4] = Ad, c, 1.0
    Ta = np.zeros((T, 5, 1))
    Ta[:, :4, 0] = Bd
    return Ts, Ta


def tvlqr(params: CartPoleParams, states, forces, Q, R, S_final, offset=None) -> TVLQR:
    r"""Finite-horizon LQR along a trajectory, ending in a parent's cost-to-go.

    Parameters
    ----------
    params : CartPoleParams
    states : array_like, shape (T + 1, 4)
        The nominal trajectory ``[x, x_dot, theta, theta_dot]``.
    forces : array_like, shape (T,)
        Its forces (N).
    Q : array_like, shape (4,) or (4, 4)
        Running state weights (cost form, per step).
    R : float
        Running force weight (per step, per N²).
    S_final : array_like, shape (4, 4)
        The parent's cost-to-go matrix :math:`S_p` (the goal's DARE solution
        for a branch that ends at the goal).
    offset : array_like, shape (4,), optional
        :math:`e = \bar s_T - \bar s_p`, the end of the trajectory relative to
        the parent node (angle wrapped); default 0.

    Returns
    -------
    TVLQR

    Notes
    -----
    Along an equilibrium (:math:`\bar s_k = 0`, :math:`\bar a_k = 0`) with
    :math:`S_p` the DARE solution, every :math:`S_k = S_p` and every
    :math:`K_k` is the time-invariant LQR gain (``tests/test_lqr_trees.py``).
    """
    Q, R = _weights(Q, R)
    S_final = as_matrix(S_final, (4, 4), "S_final")
    e = np.zeros(4) if offset is None else as_matrix(offset, (4,), "offset")
    Ts, Ta = affine_systems(params, states, forces)
    T = Ts.shape[0]
    Rs = np.zeros((5, 5))
    Rs[:4, :4] = -Q
    P = np.zeros((5, 5))                      # cost-to-go of [z; 1], cost form
    Se = S_final @ e
    P[:4, :4], P[:4, 4], P[4, :4], P[4, 4] = S_final, Se, Se, e @ Se
    V = -P
    K = np.empty((T, 4))
    k = np.empty(T)
    S = np.empty((T + 1, 4, 4))
    S[T] = S_final
    for t in range(T - 1, -1, -1):
        gain, V = lqr._riccati_step(V, Ts[t], Ta[t], Rs, np.array([[-R]]))
        K[t], k[t] = gain[0, :4], gain[0, 4]
        S[t] = -V[:4, :4]
    return TVLQR(K=K, k=k, S=S)
