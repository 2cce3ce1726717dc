r"""Before an LQR design: can the input steer the state, can the cost see it, and a first guess of the weights.

Three questions a control engineer asks before calling a Riccati solver:

* **Controllability** (Kalman's rank test): the pair :math:`(A, B)` with
  :math:`n` states is controllable if and only if
  :math:`\mathcal C = [B, AB, \dots, A^{n-1}B]` has rank :math:`n`.
  :func:`controllability_matrix` builds :math:`\mathcal C` (python-control's
  :func:`control.ctrb`), :func:`controllability_rank` counts it.
* **Which modes?** The Popov-Belevitch-Hautus (PBH) test: an eigenvalue
  :math:`\lambda` of :math:`A` is uncontrollable if and only if
  :math:`[\lambda I - A,\ B]` has rank below :math:`n`
  (:func:`uncontrollable_modes`). A pair is *stabilisable* when every
  uncontrollable mode is stable, *detectable* (with a state weight
  :math:`Q = C^\top C`) when every mode unobservable through :math:`C` is
  stable (:func:`is_stabilisable`, :func:`is_detectable`). Together they are
  what the algebraic Riccati equation needs for a stabilising solution that the
  Riccati recursion converges to.
* **Bryson's rule** for a first :math:`Q` and :math:`R`: scale each state and
  input by the largest value one is willing to accept,
  :math:`Q_{ii} = 1 / s_{i,\max}^2`, :math:`R = 1 / a_{\max}^2`
  (Bryson and Ho 1975; Franklin, Powell and Emami-Naeini, *Feedback Control of
  Dynamic Systems*) (:func:`bryson_weights`).
"""

from __future__ import annotations

import control
import numpy as np

from .._validate import check_system, square_matrix

__all__ = [
    "controllability_matrix", "controllability_rank", "uncontrollable_modes",
    "is_stabilisable", "is_detectable", "bryson_weights",
]


def _rank_tol(M: np.ndarray, tol) -> float:
    if tol is None:
        sv = np.linalg.svd(M, compute_uv=False)
        return max(M.shape) * np.finfo(float).eps * (float(sv[0]) if sv.size else 0.0)
    if not np.isfinite(tol) or tol < 0:
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    return float(tol)


def controllability_matrix(A, B) -> np.ndarray:
    r"""Kalman's controllability matrix :math:`\mathcal C = [B, AB, \dots, A^{n-1}B]`.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix (continuous :math:`A` or discrete :math:`T_s`).
    B : array_like, shape (n, m)
        Input matrix (:math:`B` or :math:`T_a`).

    Returns
    -------
    ndarray, shape (n, n m)
        python-control's ``control.ctrb(A, B)``.
    """
    A, B = check_system(A, B, ("A", "B"))
    return np.asarray(control.ctrb(A, B))


def controllability_rank(A, B, tol=None) -> int:
    """Rank of :func:`controllability_matrix`; the pair is controllable when it equals n.

    ``tol`` is the singular-value threshold (default: n m eps times the largest
    singular value, numpy's rule).
    """
    C = controllability_matrix(A, B)
    sv = np.linalg.svd(C, compute_uv=False)
    return int(np.sum(sv > _rank_tol(C, tol)))


def uncontrollable_modes(A, B, tol=1e-9) -> np.ndarray:
    r"""The eigenvalues of A that the input cannot move (the PBH test).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : float
        An eigenvalue :math:`\lambda` is uncontrollable when the smallest singular
        value of :math:`[\lambda I - A,\ B]` is below ``tol`` times the largest
        singular value of :math:`[A, B]`.

    Returns
    -------
    ndarray, shape (k,), complex
        The uncontrollable eigenvalues (empty for a controllable pair). A
        repeated eigenvalue appears as often as the rank of
        :math:`[\lambda I - A,\ B]` falls short of n (the number of independent
        uncontrollable directions it has), not as often as it repeats.
    """
    A, B = check_system(A, B, ("A", "B"))
    n = A.shape[0]
    scale = float(np.linalg.norm(np.hstack([A, B]), 2)) or 1.0
    distinct = []
    for lam in np.linalg.eigvals(A):        # a defective eigenvalue comes back as a cluster: keep one
        if not any(abs(lam - d) <= 1e-6 * max(1.0, abs(d)) for d in distinct):
            distinct.append(lam)
    out = []
    for lam in distinct:
        sv = np.linalg.svd(np.hstack([lam * np.eye(n) - A, B]), compute_uv=False)
        out.extend([lam] * int(np.sum(sv < tol * scale)))
    return np.asarray(out, dtype=complex)


def _stable(lams: np.ndarray, discrete: bool, margin: float) -> bool:
    if lams.size == 0:
        return True
    return bool(np.all(np.abs(lams) < 1 - margin) if discrete else np.all(lams.real < -margin))


def _check_discrete(discrete):
    if not isinstance(discrete, bool):
        raise TypeError(f"discrete must be a bool, got {type(discrete).__name__}")


def is_stabilisable(A, B, discrete: bool, tol=1e-9) -> bool:
    """True when every uncontrollable mode of (A, B) is stable.

    Stable means ``|λ| < 1`` for ``discrete=True`` (the pair ``(Ts, Ta)``) and
    ``Re λ < 0`` for ``discrete=False`` (the pair ``(A, B)``). A mode on the
    boundary (``|λ| = 1``, ``Re λ = 0``) is not stable.
    """
    _check_discrete(discrete)
    return _stable(uncontrollable_modes(A, B, tol), discrete, margin=1e-9)


def is_detectable(A, Q, discrete: bool, tol=1e-9) -> bool:
    r"""True when every mode that the state weight :math:`Q` cannot see is stable.

    With :math:`Q = C^\top C`, detectability of :math:`(A, C)` is stabilisability
    of the dual pair :math:`(A^\top, C^\top)`. A positive definite :math:`Q` sees
    every mode, so the pair is then detectable whatever :math:`A` is.

    Parameters
    ----------
    A : array_like, shape (n, n)
    Q : array_like, shape (n, n)
        Symmetric positive semidefinite state weight (cost form).
    discrete : bool
    """
    _check_discrete(discrete)
    A = square_matrix(A, "A")
    Q = square_matrix(Q, "Q")
    if Q.shape != A.shape:
        raise ValueError(f"Incompatible dimensions of Q: expected {A.shape} but found {Q.shape}")
    w, U = np.linalg.eigh(0.5 * (Q + Q.T))
    if np.min(w) < -1e-10 * max(1.0, float(np.max(np.abs(w)))):
        raise ValueError(f"Q must be positive semidefinite; its eigenvalues are {np.round(w, 6).tolist()}")
    C = (U * np.sqrt(np.clip(w, 0.0, None))).T          # Q = C^T C
    return is_stabilisable(A.T, C.T, discrete, tol)


def bryson_weights(state_max, force_max):
    r"""Bryson's rule: cost-form weights that make every term 1 at its largest acceptable value.

    .. math::

        Q = \operatorname{diag}\left(\frac{1}{s_{1,\max}^2}, \dots, \frac{1}{s_{n,\max}^2}\right),
        \qquad R = \frac{1}{a_{\max}^2}

    Parameters
    ----------
    state_max : array_like, shape (n,)
        The largest acceptable excursion of each state, in its unit (for the
        cart-pole: m, m/s, rad, rad/s), > 0. ``inf`` gives that state no weight.
    force_max : float
        The largest acceptable force (N), > 0.

    Returns
    -------
    Q : ndarray, shape (n, n)
    R : ndarray, shape (1, 1)
    """
    try:
        s = np.asarray(state_max, dtype=np.float64)
        f = float(force_max)
    except (TypeError, ValueError) as exc:
        raise TypeError("state_max must be numbers and force_max a number") from exc
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"state_max must have shape (n,), got shape {s.shape}")
    if np.any(np.isnan(s)) or np.any(s <= 0):
        raise ValueError(f"state_max must be > 0 (inf for no weight), got {s.tolist()}")
    if not np.isfinite(f) or f <= 0:
        raise ValueError(f"force_max must be finite and > 0 (N), got {force_max!r}")
    return np.diag(1.0 / s**2), np.array([[1.0 / f**2]])
