r"""Report 003's "variant of LQR-trees": the nearest control point's LQR gain, used as though about the origin.

Report ``003`` linearises the cart-pole about random control points
:math:`(\theta, \dot\theta) = (r_i, s_i)` (with :math:`x = \dot x = 0` and
:math:`F = 0`), designs a continuous-time LQR for each, :math:`K_i` for
:math:`Q = \mathrm{diag}(0.01, 2048, 1, 1)` and :math:`R = 0.3`, and at every
step applies the gain of the nearest control point to the state itself,

.. math:: a = K_{i^*(s)}\, s, \qquad i^*(s) = \arg\min_i \|(\theta, \dot\theta) - (r_i, s_i)\| ,

"as though" each linearisation were about the origin: the affine term
:math:`f(\bar s_i) - A_i \bar s_i` of the expansion
:math:`\dot s \approx f(\bar s_i) + A_i (s - \bar s_i) + B_i a` is dropped, and
no basin is checked. :func:`point_gains` also computes the gains *with* the
affine term (the swing-up chapter's 5-state system in absolute coordinates,
:math:`a = K_i [s; 1]`), so that the chapter can measure what the dropped term
costs.
"""

from __future__ import annotations

import numpy as np

from ..control import lqr
from .._validate import as_state, check_params, integer
from ..system.linearization import linearize
from ..params import CartPoleParams
from ..system.simulate import wrap_angle

__all__ = ["Q_003", "R_003", "control_points", "point_gains", "NearestPointPolicy", "convergence_step",
           "local_equilibrium"]

#: Report 003's weights (continuous-time cost form).
Q_003 = np.diag([0.01, 2048.0, 1.0, 1.0])
R_003 = 0.3


def control_points(n: int, seed: int, theta_range=(-np.pi / 2, np.pi / 2), theta_dot_range=(-2.0, 2.0),
                   include_origin: bool = True) -> np.ndarray:
    """Random control points ``(theta (rad), theta_dot (rad/s))``, shape (n + include_origin, 2).

    The origin, if included, is the first point; the others are uniform in the
    two ranges, drawn from ``numpy.random.default_rng(seed)``.
    """
    integer(n, "n", 0)
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(*theta_range, size=n), rng.uniform(*theta_dot_range, size=n)])
    return np.vstack([np.zeros((1, 2)), pts]) if include_origin else pts


def _reference(point):
    return np.array([0.0, 0.0, float(point[0]), float(point[1])])


def point_gains(params: CartPoleParams, points, Q=Q_003, R=R_003, method: str = "continuous",
                horizon: int = 1500) -> np.ndarray:
    r"""LQR gains about each control point, in the convention :math:`a = K s`.

    Parameters
    ----------
    params : CartPoleParams
    points : array_like, shape (M, 2)
        ``(theta, theta_dot)`` of each control point (x = x_dot = 0, F = 0).
    Q : array_like, shape (4, 4)
        Continuous-time state weights.
    R : float
        Continuous-time force weight.
    method : {"continuous", "discrete", "affine"}
        ``"continuous"``: the report's design, ``lqr_gain(A_i, B_i, Q, R)``,
        shape (M, 4). ``"discrete"``: the Euler model ``I + dt A_i``, ``dt B_i``
        with weights ``Q dt``, ``R dt`` (finite-horizon Riccati), shape (M, 4).
        ``"affine"``: the same with the affine 5th state in absolute
        coordinates, :math:`a = K_i [s; 1]`, shape (M, 5).
    horizon : int
        Riccati steps for the discrete methods.

    Returns
    -------
    ndarray, shape (M, 4) or (M, 5)
    """
    check_params(params)
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (M, 2) = (theta, theta_dot), got {np.shape(points)}")
    if method not in ("continuous", "discrete", "affine"):
        raise ValueError(f"method must be 'continuous', 'discrete' or 'affine', got {method!r}")
    Q = np.asarray(Q, dtype=np.float64)
    out = []
    dt = params.dt
    for pt in pts:
        ref = _reference(pt)
        if method == "continuous":
            _, A, B = linearize(params, ref)
            out.append(lqr.lqr_gain(A, B, Q, R)[0])
        elif method == "discrete":
            _, A, B = linearize(params, ref)
            Ts, Ta = lqr.discretize_euler(A, B, dt)
            out.append(lqr.finite_horizon_lqr(Ts, Ta, -Q * dt, -R * dt, horizon)[0])
        else:
            Ts, Ta = lqr.affine_discrete_system(params, ref, coordinates="absolute")
            Rs = np.zeros((5, 5))
            Rs[:4, :4] = -Q * dt
            out.append(lqr.finite_horizon_lqr(Ts, Ta, Rs, -R * dt, horizon)[0])
    return np.array(out)


def local_equilibrium(params: CartPoleParams, point, K) -> np.ndarray:
    r"""Where the local model says the report's controller about ``point`` settles.

    With the affine term kept, the model about :math:`\bar s` is
    :math:`\dot s = c + (A + B K) s` (:math:`c = f(\bar s) - A \bar s`) under
    :math:`a = K s`; it rests at :math:`s^* = -(A + B K)^{-1} c`, not at the
    origin unless :math:`c = 0`.

    Returns
    -------
    ndarray, shape (4,)
    """
    ref = _reference(point)
    f0, A, B = linearize(params, ref)
    c = f0 - A @ ref
    return -np.linalg.solve(A + B @ np.asarray(K, dtype=np.float64).reshape(1, 4), c)


class NearestPointPolicy:
    r"""Batch policy: the gain of the control point nearest in :math:`(\theta, \dot\theta)`.

    Parameters
    ----------
    points : array_like, shape (M, 2)
    gains : array_like, shape (M, 4) or (M, 5)
        With 5 columns the state is augmented by a constant 1 (:math:`a = K [s; 1]`).

    Notes
    -----
    The angle distance is wrapped; ties go to the lower index. The nearest
    point is chosen by Euclidean distance in rad and rad/s, as the report does.
    """

    def __init__(self, points, gains):
        self.points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        self.gains = np.atleast_2d(np.asarray(gains, dtype=np.float64))
        if self.points.ndim != 2 or self.points.shape[1] != 2 or not np.all(np.isfinite(self.points)):
            raise ValueError(f"points must be finite with shape (M, 2) = (theta, theta_dot), got shape "
                             f"{np.shape(points)}")
        if self.gains.shape[0] != self.points.shape[0] or self.gains.shape[1] not in (4, 5):
            raise ValueError(f"gains must have shape ({self.points.shape[0]}, 4 or 5), got {self.gains.shape}")

    def nearest(self, states) -> np.ndarray:
        """Index of the nearest control point for each state, shape (...)."""
        s = as_state(states)
        dth = wrap_angle(s[..., None, 2] - self.points[:, 0])
        dom = s[..., None, 3] - self.points[:, 1]
        return np.argmin(dth**2 + dom**2, axis=-1)

    def __call__(self, states):
        s = np.asarray(states, dtype=np.float64)
        i = self.nearest(s)
        K = self.gains[i]
        d = s.copy()
        d[..., 2] = wrap_angle(d[..., 2])
        a = d[..., 0] * K[..., 0] + d[..., 1] * K[..., 1] + d[..., 2] * K[..., 2] + d[..., 3] * K[..., 3]
        return a + K[..., 4] if self.gains.shape[1] == 5 else a


def convergence_step(states, eps: float = 0.01, components=(0, 1, 2, 3)) -> np.ndarray:
    r"""First step at which :math:`\|s_k\|_2 < \varepsilon` (over ``components``), or -1 if never.

    Report 003's measure of speed: "iterations before bringing the system to
    within epsilon of .01 from the origin" (angle wrapped).

    Parameters
    ----------
    states : array_like, shape (T + 1, ..., 4)
    eps : float
    components : sequence of int
        Which state components enter the norm.

    Returns
    -------
    ndarray of int, shape (...)
    """
    s = np.asarray(states, dtype=np.float64).copy()
    s[..., 2] = wrap_angle(s[..., 2])
    norm = np.sqrt(np.sum(s[..., list(components)] ** 2, axis=-1))
    inside = norm < eps
    return np.where(inside.any(axis=0), inside.argmax(axis=0), -1)
