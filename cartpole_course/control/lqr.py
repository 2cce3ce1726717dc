r"""Discrete-time LQR in the reward form of *Algorithms for Decision Making*.

The course follows the blog posts (seed ``000``) and Kochenderfer et al. (2022,
Sec. 7.8): dynamics :math:`s' = T_s s + T_a a`, a reward
:math:`R(s, a) = s^\top R_s s + a^\top R_a a` to be **maximised**, with
:math:`R_s` negative semidefinite and :math:`R_a` negative definite, and a
policy :math:`a = K s`.

The cost form of python-control and scipy minimises
:math:`x^\top Q x + u^\top R u` with :math:`u = -K_\mathrm{control}\,x`. The two
are the same problem with

.. math::

    R_s = -Q, \qquad R_a = -R, \qquad K = -K_\mathrm{control}.

This module writes by hand only what the course teaches (the backward Riccati
recursion, :func:`riccati_step` and :func:`finite_horizon_lqr`, which also works
on the affine "5th state" system that :func:`control.dlqr` rejects) and wraps
python-control and scipy for the rest.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .._validate import (as_matrix, check_definite, check_params, check_rewards, check_system, integer,
                        positive_dt, weight_matrix)
from ..system.linearization import linearize
from ..params import CartPoleParams

__all__ = [
    "reward_to_cost", "cost_to_reward",
    "discretize_euler", "discretize_zoh",
    "augment_affine", "affine_discrete_system", "upright_discrete_system",
    "riccati_step", "finite_horizon_lqr",
    "dlqr_gain", "lqr_gain",
]

_METHODS = ("euler", "zoh")
_COORDINATES = ("absolute", "deviation")


# --- conventions ----------------------------------------------------------------
def reward_to_cost(Rs, Ra):
    """``(Q, R) = (-Rs, -Ra)``: reward-form weights to python-control's cost form."""
    Rs = weight_matrix(Rs, np.shape(Rs)[0] if np.ndim(Rs) else 1, "Rs")
    Ra = weight_matrix(Ra, np.shape(Ra)[0] if np.ndim(Ra) else 1, "Ra")
    return -Rs, -Ra


def cost_to_reward(Q, R):
    """``(Rs, Ra) = (-Q, -R)``: cost-form weights to the reward form of this module."""
    Q = weight_matrix(Q, np.shape(Q)[0] if np.ndim(Q) else 1, "Q")
    R = weight_matrix(R, np.shape(R)[0] if np.ndim(R) else 1, "R")
    return -Q, -R


# --- discretisation ---------------------------------------------------------------
def discretize_euler(A, B, dt):
    r"""Forward-Euler discretisation of :math:`\dot s = A s + B a`.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Continuous-time state matrix (1/s).
    B : array_like, shape (n, m)
        Continuous-time input matrix.
    dt : float
        Time step Δt (s), > 0.

    Returns
    -------
    Ts : ndarray, shape (n, n)
    Ta : ndarray, shape (n, m)

    Notes
    -----
    What the blog does (seed ``000``) and what Gymnasium's ``"euler"`` step is
    to first order:

    .. math:: T_s = I + \Delta t\,A, \qquad T_a = \Delta t\,B
    """
    A, B = check_system(A, B, ("A", "B"))
    dt = positive_dt(dt)
    return np.eye(A.shape[0]) + dt * A, dt * B


def discretize_zoh(A, B, dt):
    r"""Exact discretisation of :math:`\dot s = A s + B a` with the input held over each step.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    dt : float
        Time step Δt (s), > 0.

    Returns
    -------
    Ts : ndarray, shape (n, n)
        :math:`e^{A\Delta t}`.
    Ta : ndarray, shape (n, m)
        :math:`\int_0^{\Delta t} e^{A\tau}\,d\tau\,B`.

    Notes
    -----
    Both come from one matrix exponential (Van Loan's block trick):

    .. math::

        \exp\left(\begin{bmatrix} A & B \\ 0 & 0 \end{bmatrix}\Delta t\right)
        = \begin{bmatrix} T_s & T_a \\ 0 & I \end{bmatrix}
    """
    A, B = check_system(A, B, ("A", "B"))
    dt = positive_dt(dt)
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    E = scipy.linalg.expm(block * dt)
    return E[:n, :n], E[:n, n:]


def _discretize(A, B, dt, method):
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    return discretize_euler(A, B, dt) if method == "euler" else discretize_zoh(A, B, dt)


# --- the affine "5th state" -------------------------------------------------------
def augment_affine(f0, A, B, state_ref, force_ref=0.0, coordinates: str = "absolute"):
    r"""Append a constant state 1 so that an affine linearisation becomes linear.

    Parameters
    ----------
    f0 : array_like, shape (n,)
        :math:`f(s_\mathrm{ref}, a_\mathrm{ref})`, from :func:`cartpole_course.linearize`.
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    state_ref : array_like, shape (n,)
    force_ref : float or array_like, shape (m,), optional
    coordinates : {"absolute", "deviation"}
        ``"absolute"`` (the blog's printed matrices): the state is
        :math:`[s; 1]`. ``"deviation"``: the state is
        :math:`[s - s_\mathrm{ref}; 1]`. The input is the force :math:`a`
        itself in both.

    Returns
    -------
    A_aug : ndarray, shape (n + 1, n + 1)
        ``[[A, c], [0, 0]]``, continuous time.
    B_aug : ndarray, shape (n + 1, m)
        ``[[B], [0]]``.

    Notes
    -----
    With :math:`\dot s \approx f_0 + A(s - s_\mathrm{ref}) + B(a - a_\mathrm{ref})`
    (seed ``000``, "Cart Pole with Actuator Limits"),

    .. math::

        \frac{d}{dt}\begin{bmatrix} z \\ 1 \end{bmatrix}
        = \begin{bmatrix} A & c \\ 0 & 0 \end{bmatrix}\begin{bmatrix} z \\ 1 \end{bmatrix}
        + \begin{bmatrix} B \\ 0 \end{bmatrix} a,
        \qquad
        c = \begin{cases} f_0 - A s_\mathrm{ref} - B a_\mathrm{ref}, & z = s
            \text{ (absolute)}\\ f_0 - B a_\mathrm{ref}, & z = s - s_\mathrm{ref}
            \text{ (deviation)}\end{cases}

    Discretise the result with :func:`discretize_euler` (giving the blog's
    :math:`\begin{bmatrix} I + \Delta t J_s & \Delta t\,c \\ 0 & 1\end{bmatrix}`)
    or :func:`discretize_zoh`. The constant state is uncontrollable, so use
    :func:`finite_horizon_lqr` with a zero weight on it; :func:`control.dlqr`
    refuses such a system.
    """
    if coordinates not in _COORDINATES:
        raise ValueError(f"coordinates must be one of {_COORDINATES}, got {coordinates!r}")
    A, B = check_system(A, B, ("A", "B"))
    n, m = B.shape
    f0 = as_matrix(f0, (n,), "f0")
    s_ref = as_matrix(state_ref, (n,), "state_ref")
    a_ref = as_matrix(np.reshape(force_ref, -1) if np.ndim(force_ref) else [force_ref], (m,), "force_ref")
    c = f0 - B @ a_ref - (A @ s_ref if coordinates == "absolute" else 0.0)
    A_aug = np.zeros((n + 1, n + 1))
    A_aug[:n, :n], A_aug[:n, n] = A, c
    B_aug = np.zeros((n + 1, m))
    B_aug[:n] = B
    return A_aug, B_aug


def affine_discrete_system(params: CartPoleParams, state_ref, force_ref=0.0, dt=None,
                           method: str = "euler", coordinates: str = "absolute"):
    r"""The blog's 5-state discrete system about any reference state.

    Parameters
    ----------
    params : CartPoleParams
    state_ref : array_like, shape (4,)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
    force_ref : float, optional
        Reference force (N); the blog uses 0.
    dt : float, optional
        Time step (s); ``params.dt`` if None.
    method : {"euler", "zoh"}
        :func:`discretize_euler` (the blog) or :func:`discretize_zoh`.
    coordinates : {"absolute", "deviation"}
        See :func:`augment_affine`.

    Returns
    -------
    Ts : ndarray, shape (5, 5)
    Ta : ndarray, shape (5, 1)

    Notes
    -----
    With Euler, absolute coordinates and Δt = 0.02 this is the matrix the blog
    prints for :math:`s_\mathrm{ref} = [1.0, 0.3, 0.5, 0.7]`, and
    :func:`finite_horizon_lqr` with ``Rs = diag(-5, -1, -5, -1, 0)``, ``Ra = -1``
    gives the blog's :math:`K = [2.080, 3.971, 44.59, 17.50, 2.589]`. That gain
    belongs to the absolute state: apply it as :math:`a = K [s; 1]`. (The blog
    writes :math:`a = K [s - s_\mathrm{ref}; 1]`; for that policy use
    ``coordinates="deviation"``, which changes only the last entry of K.)
    """
    check_params(params)
    dt = params.dt if dt is None else positive_dt(dt)
    f0, A, B = linearize(params, state_ref, force_ref)
    A_aug, B_aug = augment_affine(f0, A, B, state_ref, force_ref, coordinates=coordinates)
    return _discretize(A_aug, B_aug, dt, method)


def upright_discrete_system(params: CartPoleParams, dt=None, method: str = "euler"):
    r"""``(Ts (4, 4), Ta (4, 1))``: the upright linearisation, discretised.

    With ``method="euler"`` this is the blog's
    :math:`T_s = I + \Delta t A`, :math:`T_a = \Delta t B` ("Cart Pole
    Controllers", seed ``000``). ``dt`` defaults to ``params.dt`` (s).
    """
    check_params(params)
    dt = params.dt if dt is None else positive_dt(dt)
    _, A, B = linearize(params, np.zeros(4), 0.0)
    return _discretize(A, B, dt, method)


# --- the Riccati recursion ------------------------------------------------------------
def _riccati_step(V, Ts, Ta, Rs, Ra):
    VTa = V @ Ta
    K = -np.linalg.solve(Ta.T @ VTa + Ra, VTa.T @ Ts)
    V_new = Rs + Ts.T @ V @ Ts + (Ts.T @ VTa) @ K
    return K, 0.5 * (V_new + V_new.T)


def riccati_step(V, Ts, Ta, Rs, Ra):
    r"""One backward step of the Riccati recursion, reward form.

    Parameters
    ----------
    V : array_like, shape (n, n)
        Value matrix with :math:`h - 1` steps to go: the optimal reward from
        state :math:`s` is :math:`s^\top V s`. Symmetric, negative semidefinite
        (zero at the end of the horizon).
    Ts : array_like, shape (n, n)
    Ta : array_like, shape (n, m)
    Rs : array_like, shape (n, n)
        Symmetric negative semidefinite.
    Ra : array_like, shape (m, m) or float
        Symmetric negative definite.

    Returns
    -------
    K : ndarray, shape (m, n)
        Optimal gain with :math:`h` steps to go, :math:`a = K s`.
    V_new : ndarray, shape (n, n)
        Value matrix with :math:`h` steps to go.

    Notes
    -----
    Kochenderfer et al. (2022), Sec. 7.8, as used in the blog (seed ``000``):

    .. math::

        K &= -\left(T_a^\top V T_a + R_a\right)^{-1} T_a^\top V T_s, \\
        V_\mathrm{new} &= R_s + T_s^\top V T_s + T_s^\top V T_a K
        = R_s + T_s^\top\!\left(V - V T_a (T_a^\top V T_a + R_a)^{-1} T_a^\top V\right) T_s.
    """
    Ts, Ta = check_system(Ts, Ta)
    n, m = Ta.shape
    Rs, Ra = check_rewards(Rs, Ra, n, m)
    V = weight_matrix(V, n, "V")
    check_definite(V, "V", -1, strict=False, form="reward")
    return _riccati_step(V, Ts, Ta, Rs, Ra)


def finite_horizon_lqr(Ts, Ta, Rs, Ra, horizon: int, return_sequence: bool = False):
    r"""Optimal linear policy :math:`a = K s` of the finite-horizon LQR problem, reward form.

    Maximise :math:`\sum_{k=1}^{h} s_k^\top R_s s_k + a_k^\top R_a a_k` subject to
    :math:`s_{k+1} = T_s s_k + T_a a_k` (Kochenderfer et al. 2022, Sec. 7.8; seed
    ``000``), by :func:`riccati_step` from :math:`V = 0`.

    Parameters
    ----------
    Ts : array_like, shape (n, n)
    Ta : array_like, shape (n, m)
    Rs : array_like, shape (n, n)
        Symmetric negative semidefinite (:math:`R_s = -Q`).
    Ra : array_like, shape (m, m) or float
        Symmetric negative definite (:math:`R_a = -R`).
    horizon : int
        Number of steps h >= 1.
    return_sequence : bool
        Return every gain and value matrix instead of the first gain.

    Returns
    -------
    K : ndarray, shape (m, n)
        If ``return_sequence`` is False: the gain of the first step, the one with
        the whole horizon ahead. As the horizon grows it converges to the
        infinite-horizon gain, ``-control.dlqr(Ts, Ta, -Rs, -Ra)[0]``.
    gains, values : ndarray, shape (horizon, m, n) and (horizon + 1, n, n)
        If ``return_sequence`` is True: ``gains[k]`` is the gain at step k
        (``gains[0]`` the first step, ``gains[-1]`` the last, which is 0) and
        ``values[k]`` the value matrix at step k (``values[-1] = 0``).

    Notes
    -----
    Unlike :func:`control.dlqr` this needs neither stabilisability nor
    detectability, so it works on the affine systems of
    :func:`affine_discrete_system`.
    """
    Ts, Ta = check_system(Ts, Ta)
    n, m = Ta.shape
    Rs, Ra = check_rewards(Rs, Ra, n, m)
    horizon = integer(horizon, "horizon", 1, type_error=TypeError)
    if not isinstance(return_sequence, bool):
        raise TypeError(f"return_sequence must be a bool, got {type(return_sequence).__name__}")
    V = np.zeros((n, n))
    gains = np.empty((horizon, m, n)) if return_sequence else None
    values = np.empty((horizon + 1, n, n)) if return_sequence else None
    if return_sequence:
        values[horizon] = V
    for k in range(horizon - 1, -1, -1):
        K, V = _riccati_step(V, Ts, Ta, Rs, Ra)
        if return_sequence:
            gains[k], values[k] = K, V
    return (gains, values) if return_sequence else K


# --- thin wrappers of python-control -----------------------------------------------------
def _cost_weights(Q, R, n, m):
    Q = weight_matrix(Q, n, "Q")
    R = weight_matrix(R, m, "R")
    check_definite(Q, "Q", +1, strict=False, form="cost")
    check_definite(R, "R", +1, strict=True, form="cost")
    return Q, R


def dlqr_gain(Ts, Ta, Q, R):
    r"""Infinite-horizon discrete LQR gain in this course's convention :math:`a = K s`.

    Parameters
    ----------
    Ts : array_like, shape (n, n)
    Ta : array_like, shape (n, m)
    Q : array_like, shape (n, n)
        Cost form: symmetric positive semidefinite (:math:`Q = -R_s`).
    R : array_like, shape (m, m) or float
        Symmetric positive definite (:math:`R = -R_a`).

    Returns
    -------
    K : ndarray, shape (m, n)
        ``-control.dlqr(Ts, Ta, Q, R)[0]``.
    """
    Ts, Ta = check_system(Ts, Ta)
    Q, R = _cost_weights(Q, R, *Ta.shape)
    import control  # on first use: python-control (with scipy.signal) is slow to import

    return -np.asarray(control.dlqr(Ts, Ta, Q, R)[0])


def lqr_gain(A, B, Q, R):
    r"""Continuous-time LQR gain in this course's convention :math:`a = K s`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    Q : array_like, shape (n, n)
        Symmetric positive semidefinite.
    R : array_like, shape (m, m) or float
        Symmetric positive definite.

    Returns
    -------
    K : ndarray, shape (m, n)
        ``-control.lqr(A, B, Q, R)[0]``, which minimises
        :math:`\int_0^\infty s^\top Q s + a^\top R a\,dt`.
    """
    A, B = check_system(A, B, ("A", "B"))
    Q, R = _cost_weights(Q, R, *B.shape)
    import control

    return -np.asarray(control.lqr(A, B, Q, R)[0])
