r"""Summary numbers of a closed-loop rollout: settling step, overshoot, peak force.

These are the measures the lab reports use to compare LQR designs (seeds
``001`` and ``002``): how many steps until every state stays within a band
around zero, how far the response swings past zero, and the largest force
applied. All functions take arrays with time on the first axis, as
:class:`cartpole_course.Rollout` stores them, and work on batches of rollouts.
"""

from __future__ import annotations

import numpy as np

from .._validate import tolerances
from ..system.simulate import wrap_angle

__all__ = ["settling_step", "upright_time", "overshoot", "peak_force"]

_COMPONENTS = ("x", "x_dot", "theta", "theta_dot")


def _as_trajectory(states, name: str = "states") -> np.ndarray:
    try:
        arr = np.asarray(states, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(states).__name__}") from exc
    if arr.ndim < 2 or arr.shape[-1] != 4:
        raise ValueError(
            f"{name} must have shape (T, ..., 4): time first, then any batch axes, then "
            f"[x, x_dot, theta, theta_dot]; got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one time step, got shape {arr.shape}")
    if np.isnan(arr).any():
        raise ValueError(f"{name} must not contain NaN")
    return arr


def _as_components(components) -> tuple:
    if isinstance(components, (str, int, np.integer)):
        components = (components,)
    out = []
    for c in components:
        if isinstance(c, str):
            if c not in _COMPONENTS:
                raise ValueError(f"components: unknown name {c!r}; expected one of {_COMPONENTS} or 0-3")
            out.append(_COMPONENTS.index(c))
        elif isinstance(c, (int, np.integer)) and not isinstance(c, bool) and 0 <= c < 4:
            out.append(int(c))
        else:
            raise ValueError(f"components: expected names from {_COMPONENTS} or indices 0-3, got {c!r}")
    if not out:
        raise ValueError("components must name at least one state component")
    return tuple(out)


def settling_step(states, tol=0.003, components=(0, 1, 2, 3)) -> np.ndarray:
    r"""First step from which the chosen state components stay within ±``tol``.

    .. math::

        k^\star = \min\{k : |s_i(j)| \le \mathrm{tol}_i
        \text{ for every } j \ge k \text{ and every chosen } i\}

    This is the convergence measure of the lab reports (seed ``001``: "all the
    state values converge in the range 0 ± 0.003 after the timestamp 181").
    "Stay" is judged up to the end of the given trajectory, so give it a
    horizon well beyond the settling time.

    Parameters
    ----------
    states : array_like, shape (T, ..., 4)
        Trajectories, time first: ``states[k]`` is the state after k steps, as
        in :attr:`cartpole_course.Rollout.states`.
    tol : float or array_like, shape (4,)
        Half-width of the band (state units), > 0; one number for every
        component, or one per component ``[x (m), x_dot (m/s), theta (rad),
        theta_dot (rad/s)]``.
    components : sequence of int or str
        Which components must settle (indices 0-3 or names ``"x"``,
        ``"x_dot"``, ``"theta"``, ``"theta_dot"``); default all four.

    Returns
    -------
    ndarray of int, shape (...)
        :math:`k^\star` for each trajectory of the batch; ``-1`` where the last
        state is still outside the band (not settled within the horizon).

    Raises
    ------
    ValueError
        If ``states`` does not have shape (T, ..., 4), or ``tol`` is not
        positive and finite, or a component is unknown.

    Examples
    --------
    >>> import numpy as np
    >>> s = np.zeros((5, 4)); s[:3, 2] = [0.1, -0.01, 0.002]
    >>> int(settling_step(s, tol=0.003))
    2
    """
    s = _as_trajectory(states)
    idx = _as_components(components)
    t = tolerances(tol)[list(idx)]
    outside = np.any(np.abs(s[..., list(idx)]) > t, axis=-1)  # (T, ...)
    n = s.shape[0]
    # index of the last step outside the band, -1 if none
    steps = np.arange(n).reshape((n,) + (1,) * (outside.ndim - 1))
    last_out = np.max(np.where(outside, steps, -1), axis=0)
    return np.where(last_out == n - 1, -1, last_out + 1).astype(int)


def upright_time(times, states, tol: float = 0.05) -> np.ndarray:
    r"""First time from which the pole stays upright, \|wrap(θ)\| < ``tol``, to the end.

    The swing-up chapters' "reaches and holds the upright" measure. The angle
    is wrapped into (-π, π], so a pole that went over the top a few times still
    counts as upright.

    Parameters
    ----------
    times : array_like, shape (T,)
        Time of each state (s), as :attr:`cartpole_course.Rollout.times`.
    states : array_like, shape (T, ..., 4)
        Trajectories, time first.
    tol : float
        Half-width of the upright band (rad), > 0.

    Returns
    -------
    float or ndarray of float, shape (...)
        The time (s) for each trajectory (a float for a single one); ``inf``
        where the last state is not upright.
    """
    s = _as_trajectory(states)
    t = np.asarray(times, dtype=np.float64)
    if t.shape != (s.shape[0],):
        raise ValueError(f"times must have shape ({s.shape[0]},), one per state, got shape {t.shape}")
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be finite and > 0, got {tol!r}")
    theta = wrap_angle(s[..., 2])
    outside = ~(np.abs(theta) < tol)  # (T, ...)
    n = s.shape[0]
    steps = np.arange(n).reshape((n,) + (1,) * (outside.ndim - 1))
    last_out = np.max(np.where(outside, steps, -1), axis=0)
    out = np.where(last_out == n - 1, np.inf, t[np.minimum(last_out + 1, n - 1)])
    return float(out) if out.ndim == 0 else out


def overshoot(states, components=("x", "theta"), relative: bool = False) -> np.ndarray:
    r"""How far each chosen component swings past zero, opposite its initial sign.

    For a regulator that drives the state to zero, the overshoot of component
    :math:`i` is its largest excursion on the far side of the target:

    .. math::

        \mathrm{OS}_i = \max\Bigl(0,\; \max_k\, -\operatorname{sign}(s_i(0))\, s_i(k)\Bigr),

    and, when :math:`s_i(0) = 0`, :math:`\max_k |s_i(k)|` (any excursion is
    past the target). This follows the usual definition (peak of the response
    beyond its final value) that seed ``001`` quotes.

    Parameters
    ----------
    states : array_like, shape (T, ..., 4)
        Trajectories, time first.
    components : sequence of int or str
        Components to measure; default ``("x", "theta")``.
    relative : bool
        If True, divide by :math:`|s_i(0)|` (a fraction; ``inf`` where
        :math:`s_i(0) = 0` and the overshoot is positive, 0 where both are 0).

    Returns
    -------
    ndarray, shape (..., len(components))
        Overshoot in state units (or as a fraction of the initial value).

    Examples
    --------
    >>> import numpy as np
    >>> s = np.zeros((4, 4)); s[:, 2] = [0.05, 0.01, -0.02, 0.0]
    >>> overshoot(s, components=["theta"]).tolist()
    [0.02]
    """
    s = _as_trajectory(states)
    idx = list(_as_components(components))
    if not isinstance(relative, (bool, np.bool_)):
        raise TypeError(f"relative must be True or False, got {relative!r}")
    v = s[..., idx]  # (T, ..., C)
    v0 = v[0]
    sign = np.sign(v0)
    far = np.where(sign == 0, np.abs(v), -sign * v)
    os_ = np.maximum(0.0, far.max(axis=0))
    if relative:
        with np.errstate(divide="ignore", invalid="ignore"):
            os_ = np.where(os_ == 0, 0.0, os_ / np.abs(v0))
    return os_


def peak_force(forces) -> np.ndarray:
    r"""Largest force magnitude of each rollout, :math:`\max_k |F_k|`.

    Parameters
    ----------
    forces : array_like, shape (T, ...)
        Forces (N), time first, as in :attr:`cartpole_course.Rollout.forces`.

    Returns
    -------
    ndarray, shape (...)
        Peak \|F\| (N) for each rollout of the batch.

    Examples
    --------
    >>> float(peak_force([0.5, -2.0, 1.0]))
    2.0
    """
    try:
        f = np.asarray(forces, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"forces must be an array of numbers, got {type(forces).__name__}") from exc
    if f.ndim < 1 or f.shape[0] == 0:
        raise ValueError(f"forces must have shape (T, ...) with T >= 1, got shape {f.shape}")
    if np.isnan(f).any():
        raise ValueError("forces must not contain NaN")
    return np.abs(f).max(axis=0)
