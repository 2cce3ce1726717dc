r"""The LQR chapter's case studies: what explains the blog's gain, and report 003's printed matrices.

Both are dissections of a source document rather than lessons, so their
analysis lives here, tested (``tests/test_chapters_lqr.py``), and the chapter
shows the tables:

* :func:`blog_gain_variants`: change one thing at a time (horizon,
  discretisation, one physical parameter) and see how close the gain gets to
  the blog's printed one;
* :func:`report003_hypotheses`: the obvious ways report 003's printed gain
  could have been computed from its stated weights, each tried;
* :func:`fit_weights_to_gain` and :func:`fit_linearisation_to_riccati`: which
  problem each printed matrix of report 003 does solve;
* :func:`agrees_to_decimals` and :func:`within_float32_step`: when one of our
  numbers is a number a source prints;
* :func:`within_spread`: when a source's single number is an ordinary draw
  from our spread over many initial states.

It also holds :func:`frequency_scan`, the margins section's phase margin and
:math:`\min_\omega |1 + L|`, read off a dense frequency response. (For the
Euler loop, ``control.stability_margins`` reports crossovers at frequencies
where :math:`|L|` is far from 1, and for the continuous loop it reports an
infinite :math:`\min |1 + L|`, whose true value 1 is only approached as
:math:`\omega \to \infty`.)
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from scipy.optimize import brentq, least_squares, minimize_scalar

from ...control import lqr
from ...system.linearization import linearize_upright
from ...params import CartPoleParams

__all__ = ["BLOG_K", "REPORT003", "FrequencyScan", "agrees_to_decimals", "blog_gain_variants", "care_residual",
           "fit_linearisation_to_riccati", "fit_weights_to_gain", "frequency_scan", "max_rel_diff",
           "report003_hypotheses", "semi_implicit_system", "within_float32_step", "within_spread"]

#: The blog's printed upright gain ("Cart Pole Controllers"), in our sign a = K s.
BLOG_K = np.array([2.06942, 3.84145, 43.32, 15.745])

#: Report 003's appendix: its linearisation A_0, B_0, Riccati solution Reg_0, gain K_0, stated Q and R.
REPORT003 = {
    "A0": np.array([[0, 1, 0, 0], [0, 0, -0.717, 0], [0, 0, 0, 1], [0, 0, 15.776, 0]], dtype=float),
    "B0": np.array([[0.0], [0.97560972], [0.0], [-1.46341467]]),
    "K0": np.array([1.02469508e-02, 2.82900342e+01, 1.66686573e+02, 4.36259489e+01]),
    "P0": np.array([[4.53298014, 3.39544873, 6.33365077, 2.33470185],
                    [3.39544873, 1537.87788, 2868.69662, 1057.45491],
                    [6.33365077, 2868.69662, 5441.63425, 2005.25661],
                    [2.33470185, 1057.45491, 2005.25661, 739.152586]]),
    "Q": np.diag([0.01, 2048.0, 1.0, 1.0]),
    "R": np.array([[0.3]]),
}


def max_rel_diff(got, ref) -> float:
    """Largest relative difference, entry by entry: ``max |got - ref| / |ref|``."""
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    if got.shape != ref.shape:
        raise ValueError(f"got has shape {got.shape} but ref has shape {ref.shape}")
    return float(np.max(np.abs(got - ref) / np.abs(ref)))


def agrees_to_decimals(ours, printed, decimals: int) -> bool:
    """Whether ``ours``, rounded to ``decimals`` decimals, is the number a source prints with that many.

    >>> agrees_to_decimals(-0.71707317, -0.717, 3), agrees_to_decimals(0.97560976, 0.97560972, 8)
    (True, False)
    """
    if not isinstance(decimals, (int, np.integer)) or decimals < 0:
        raise ValueError(f"decimals must be an integer >= 0, got {decimals!r}")
    return bool(np.round(float(ours), decimals) == np.round(float(printed), decimals))


def within_float32_step(ours, printed) -> bool:
    """Whether ``ours`` is at most one single-precision step from ``printed``.

    The step is the spacing of float32 numbers at ``printed`` (about 6e-8 near
    1): a source that computed in single precision (float32) can print digits
    that differ from a double-precision result by that much.

    >>> within_float32_step(0.97560976, 0.97560972), within_float32_step(-0.71707317, -0.717)
    (True, False)
    """
    step = float(np.spacing(np.abs(np.float32(printed))))
    return bool(abs(float(ours) - float(printed)) <= step)


def within_spread(value, samples, low: float = 5.0, high: float = 95.0) -> bool:
    """Whether a source's single number is an ordinary draw from ``samples``: inside their ``low``-``high``
    percentile range (numpy's default, linear interpolation).

    >>> within_spread(180, range(100, 300)), within_spread(0.23, [0.6, 5.2, 10.2])
    (True, False)
    """
    if not 0.0 <= low < high <= 100.0:
        raise ValueError(f"need 0 <= low < high <= 100, got low={low!r}, high={high!r}")
    q_low, q_high = np.percentile(np.asarray(samples, dtype=float), [low, high])
    return bool(q_low <= value <= q_high)


def semi_implicit_system(params: CartPoleParams):
    """Linearised semi-implicit Euler step (velocities first, then positions with the new velocities).

    Returns
    -------
    Ts : ndarray, shape (4, 4)
    Ta : ndarray, shape (4, 1)
    """
    A, B = linearize_upright(params)
    dt = params.dt
    Ts, Ta = np.eye(4) + dt * A, dt * B
    for pos, vel in ((0, 1), (2, 3)):
        Ts[pos] = np.eye(4)[pos] + dt * Ts[vel]
        Ta[pos] = dt * Ta[vel]
    return Ts, Ta


def blog_gain_variants(params: CartPoleParams, Q, R, K_ref=BLOG_K):
    """Gains of the blog's problem with one thing changed at a time, and their distance from ``K_ref``.

    Parameters
    ----------
    params : CartPoleParams
        The blog's robot (``CartPoleParams.blog()``).
    Q, R : ndarray, shapes (4, 4) and (1, 1)
        Cost-form weights (the blog's reward matrices with their sign flipped).
    K_ref : ndarray, shape (4,)
        The gain to approach.

    Returns
    -------
    variants : list of (str, ndarray, float)
        Label, gain (shape (4,)) and :func:`max_rel_diff` from ``K_ref``. The
        last five are the single value of one parameter (length, dt, gravity,
        pole mass, cart mass) that brings the Euler gain closest to ``K_ref``.
    fits : dict
        Parameter name -> that best value.
    """
    Ts, Ta = lqr.upright_discrete_system(params)
    Rs, Ra = -np.asarray(Q, dtype=float), -np.asarray(R, dtype=float)

    def euler_gain(**changes):
        return lqr.dlqr_gain(*lqr.upright_discrete_system(params.replace(**changes)), Q, R)[0]

    gains = [
        ("Euler, horizon 100", lqr.finite_horizon_lqr(Ts, Ta, Rs, Ra, 100)[0]),
        ("Euler, horizon 300", lqr.finite_horizon_lqr(Ts, Ta, Rs, Ra, 300)[0]),
        ("Euler, converged (ours)", lqr.dlqr_gain(Ts, Ta, Q, R)[0]),
        ("zero-order hold", lqr.dlqr_gain(*lqr.upright_discrete_system(params, method="zoh"), Q, R)[0]),
        ("semi-implicit Euler", lqr.dlqr_gain(*semi_implicit_system(params), Q, R)[0]),
        ("continuous-time LQR", lqr.lqr_gain(*linearize_upright(params), Q, R)[0]),
    ]
    fits = {}
    for name, bounds in (("length", (0.9, 1.1)), ("dt", (0.015, 0.025)), ("gravity", (9.0, 10.5)),
                         ("mass_pole", (0.05, 0.2)), ("mass_cart", (0.8, 1.2))):
        best = minimize_scalar(lambda v, n=name: max_rel_diff(euler_gain(**{n: v}), K_ref), bounds=bounds,
                               method="bounded", options={"xatol": 1e-10})
        fits[name] = float(best.x)
        gains.append((f"best {name} = {best.x:.5g}", euler_gain(**{name: best.x})))
    return [(label, K, max_rel_diff(K, K_ref)) for label, K in gains], fits


def care_residual(P, A, B, Q, R) -> np.ndarray:
    """The continuous algebraic Riccati residual :math:`A^\\top P + P A + Q - P B R^{-1} B^\\top P`."""
    return A.T @ P + P @ A + Q - P @ B @ np.linalg.solve(R, B.T @ P)


def report003_hypotheses(params: CartPoleParams, Q=None, R=None, K0=None):
    """The obvious ways report 003's K_0 could come from its stated Q, R: each tried.

    Returns
    -------
    list of (str, ndarray, ndarray or None)
        Label, the gain it gives (our sign, shape (4,); NaN when the solver
        fails) and its Riccati solution (scaled to the continuous one, or None).
        The first entry is ``control.lqr`` itself.
    """
    Q = REPORT003["Q"] if Q is None else Q
    R = REPORT003["R"] if R is None else R
    K0 = REPORT003["K0"] if K0 is None else K0
    A, B = linearize_upright(params)
    K_lqr, P_lqr, _ = control.lqr(A, B, Q, R)
    out = [("control.lqr(A0, B0, Q, R)", -K_lqr[0], P_lqr),
           ("K = R^-1 B^T Reg_0", -np.linalg.solve(R, B.T @ REPORT003["P0"])[0], None)]
    for method in ("euler", "zoh"):  # a discrete design at the time step
        Ts, Ta = lqr.upright_discrete_system(params, method=method)
        K, P, _ = control.dlqr(Ts, Ta, Q, R)
        out.append((f"dlqr, {method}, dt = {params.dt:g}", -K[0], P * params.dt))
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)  # the continuous A, B in the discrete solver
    out.append(("solve_discrete_are(A, B, Q, R)", -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)[0], P))
    try:  # A transposed in the continuous solver
        P = scipy.linalg.solve_continuous_are(A.T, B, Q, R)
        out.append(("solve_continuous_are(A.T, B, Q, R)", -np.linalg.solve(R, B.T @ P)[0], P))
    except (ValueError, np.linalg.LinAlgError):
        out.append(("solve_continuous_are(A.T, B, Q, R)", np.full(4, np.nan), None))
    out.append(("K = R B^T P (R not inverted)", -(R @ B.T @ P_lqr)[0], P_lqr))
    best = minimize_scalar(lambda dt: max_rel_diff(-control.dlqr(*lqr.upright_discrete_system(params, dt=dt),
                                                                 Q, R)[0][0], K0),
                           bounds=(1e-3, 0.2), method="bounded")
    Ts, Ta = lqr.upright_discrete_system(params, dt=best.x)
    K, P, _ = control.dlqr(Ts, Ta, Q, R)
    out.append((f"dlqr, euler, best dt = {best.x:.3f}", -K[0], P * best.x))
    return out


def fit_weights_to_gain(A, B, K):
    """The diagonal weights ``Q_ii / R`` whose continuous LQR gain is ``K`` (our sign), by least squares.

    For the cart-pole's upright linearisation the four entries of the gain fix
    the four ratios. The fit starts from ``Q_00 / R = K[0]**2`` (for this model
    the cart-position gain is ``sqrt(Q_00 / R)``).

    Returns
    -------
    ndarray, shape (4,)
    """
    K = np.asarray(K, dtype=float)

    def gain_for(q_over_r):
        return lqr.lqr_gain(A, B, np.diag(q_over_r), 1.0)[0]

    start = np.log([K[0] ** 2, 1e3, 1.0, 10.0])
    fit = least_squares(lambda lq: gain_for(np.exp(lq)) / K - 1.0, start, xtol=1e-12, ftol=1e-12, gtol=1e-12,
                        max_nfev=400)
    return np.exp(fit.x)


def _structured(a12, a32, b1, b3):
    A = np.array([[0, 1, 0, 0], [0, 0, a12, 0], [0, 0, 0, 1], [0, 0, a32, 0]], dtype=float)
    return A, np.array([[0.0], [b1], [0.0], [b3]])


def fit_linearisation_to_riccati(P, Q, R, start):
    """The cart-pole-shaped linearisation (unknown ``A[1,2], A[3,2], B[1], B[3]``) whose Riccati solution is ``P``.

    The ten independent entries of the Riccati equation determine the four
    unknowns with six equations to spare, so an exact fit is evidence.

    Returns
    -------
    (a12, a32, b1, b3) : ndarray, shape (4,)
    A, B : the fitted matrices
    """
    iu = np.triu_indices(4)

    def residual(p):
        A, B = _structured(*p)
        return (care_residual(P, A, B, Q, R) / (np.abs(P) + 1.0))[iu]

    fit = least_squares(residual, np.asarray(start, dtype=float), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    A, B = _structured(*fit.x)
    return fit.x, A, B


@dataclass(frozen=True)
class FrequencyScan:
    """Phase margin and return difference of a loop, from :func:`frequency_scan`.

    Attributes
    ----------
    phase_margin : float
        Degrees: the smallest angle, over every crossover, between :math:`L` and -1.
    crossover : float
        The frequency (rad/s) of that crossover, where :math:`|L| = 1`.
    return_difference : float
        :math:`\\min_\\omega |1 + L|` over the scanned frequencies.
    at_frequency : float
        The frequency (rad/s) of that minimum.
    """

    phase_margin: float
    crossover: float
    return_difference: float
    at_frequency: float


def frequency_scan(A, B, K, dt=None, n_grid: int = 20_001, w_min: float = 1e-3, w_max=None) -> FrequencyScan:
    r"""Phase margin and :math:`\min_\omega |1 + L|` of :math:`L = -K (zI - A)^{-1} B` on a dense grid.

    Parameters
    ----------
    A : array_like, shape (n, n)
        :math:`A` (continuous) or :math:`T_s` (discrete).
    B : array_like, shape (n, 1)
        :math:`B` or :math:`T_a`.
    K : array_like, shape (n,)
        The gain of :math:`a = K s` (this course's sign).
    dt : float, optional
        None for continuous time (:math:`z = j\omega`), else the time step (s),
        :math:`z = e^{j\omega\Delta t}`.
    n_grid : int
        Frequencies, log-spaced from ``w_min`` to ``w_max``.
    w_min, w_max : float
        The range (rad/s). ``w_max`` defaults to 1e4 (continuous) or the Nyquist
        frequency :math:`\pi / \Delta t` (discrete).

    Returns
    -------
    FrequencyScan
        Each crossover of :math:`|L| = 1` between grid points is refined with
        ``scipy.optimize.brentq``; ``phase_margin`` is ``nan`` if there is none.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = np.asarray(B, dtype=float).reshape(-1, 1) if np.ndim(B) < 2 else np.asarray(B, dtype=float)
    if B.shape != (n, 1):
        raise ValueError(f"B must have shape ({n}, 1) (one input), got {B.shape}")
    K = np.asarray(K, dtype=float).reshape(-1)
    if K.shape != (n,):
        raise ValueError(f"K must have shape ({n},), got {np.shape(K)}")
    if dt is not None and not dt > 0:
        raise ValueError(f"dt must be > 0 or None, got {dt!r}")
    if w_max is None:
        w_max = 1e4 if dt is None else np.pi / dt

    def loop(w):
        w = np.atleast_1d(np.asarray(w, dtype=float))
        z = 1j * w if dt is None else np.exp(1j * w * dt)
        x = np.linalg.solve(z[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (len(w), n, 1)))
        return -(x[:, :, 0] @ K)

    w = np.geomspace(w_min, w_max, n_grid)
    L = loop(w)
    rd = np.abs(1.0 + L)
    i_min = int(np.argmin(rd))
    above = np.abs(L) - 1.0
    margins = []
    for i in np.nonzero(np.sign(above[:-1]) * np.sign(above[1:]) < 0)[0]:
        wc = brentq(lambda v: float(np.abs(loop(v)[0]) - 1.0), w[i], w[i + 1], xtol=1e-12)
        margins.append((180.0 - abs(float(np.degrees(np.angle(loop(wc)[0])))), wc))
    pm, wc = min(margins) if margins else (float("nan"), float("nan"))
    return FrequencyScan(float(pm), float(wc), float(rd[i_min]), float(w[i_min]))
