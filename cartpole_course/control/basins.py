r"""Basins of attraction: which initial (θ, θ̇) a controller brings to the upright and keeps there.

The blog's "Cart Pole with Actuator Limits" (seed ``000``)
plots, for initial states with :math:`x = \dot x = 0`, where LQR stabilises the
pole without the cart leaving the track, with and without the actuator limit.
:func:`basin_of_attraction` computes such a map: the whole grid is one batch
through :func:`cartpole_course.simulate`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._validate import check_params, integer, tolerances
from ..params import CartPoleParams
from ..system.simulate import simulate, wrap_angle

__all__ = ["BasinResult", "basin_of_attraction", "plot_basin", "DEFAULT_TOL"]

#: Default tolerances on ``|x| (m), |x_dot| (m/s), |theta| (rad), |theta_dot| (rad/s)``.
DEFAULT_TOL = (0.1, 0.1, 0.05, 0.1)


@dataclass(frozen=True)
class BasinResult:
    """A basin-of-attraction map from :func:`basin_of_attraction`.

    Attributes
    ----------
    theta_grid : ndarray, shape (m,)
        Initial angles (rad).
    theta_dot_grid : ndarray, shape (k,)
        Initial angular rates (rad/s).
    success : ndarray of bool, shape (m, k)
        ``success[i, j]`` for the initial state ``[0, 0, theta_grid[i],
        theta_dot_grid[j]]`` (``indexing="ij"``; transpose it for ``contourf``).
    left_track : ndarray of bool, shape (m, k)
        The cart left the track (\\|x\\| > ``params.x_threshold``) at some time.
    final_states : ndarray, shape (m, k, 4)
        States after the last step.
    area_fraction : float
        Fraction of grid points that succeed (the basin's share of the
        rectangle for a uniform grid).
    steps, hold_steps : int
    tol : ndarray, shape (4,)
    force_limit : float or None
    elapsed : float
        Wall time of the simulation (s).
    """

    theta_grid: np.ndarray
    theta_dot_grid: np.ndarray
    success: np.ndarray
    left_track: np.ndarray
    final_states: np.ndarray
    area_fraction: float
    steps: int
    hold_steps: int
    tol: np.ndarray
    force_limit: float | None
    elapsed: float

    def edge(self, theta_dot_index: int = 0) -> float:
        """Edge of the basin along the angle grid, for one column of initial rates.

        The largest ``theta_grid[i]`` such that every grid angle up to it, from
        ``theta_grid[0]``, succeeds; 0.0 if the first one fails. On a 1-D line
        of angles from 0 at rest, this is the largest tilt from which the
        controller recovers.
        """
        if not 0 <= theta_dot_index < self.success.shape[1]:
            raise ValueError(f"theta_dot_index must be in [0, {self.success.shape[1]}), got {theta_dot_index}")
        ok = self.success[:, theta_dot_index]
        first_fail = int(np.argmax(~ok)) if (~ok).any() else len(ok)
        return float(self.theta_grid[first_fail - 1]) if first_fail else 0.0


def _grid(values, name):
    try:
        g = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a 1-D array of numbers, got {type(values).__name__}") from exc
    if g.ndim != 1 or g.size < 1:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError(f"{name} must be finite")
    return g


def _one_by_one(policy, x_threshold):
    """Wrap a per-state policy ((4,) -> float) as a batch policy, skipping off-track states."""

    def batch_policy(states):
        flat = states.reshape(-1, 4)
        out = np.zeros(len(flat))
        for i, s in enumerate(flat):
            if abs(s[0]) <= x_threshold:  # simulate zeroes the force off the track anyway
                out[i] = float(policy(s))
        return out.reshape(states.shape[:-1])

    return batch_policy


def basin_of_attraction(
    policy,
    theta_grid,
    theta_dot_grid,
    params: CartPoleParams,
    steps: int = 500,
    force_limit=None,
    tol=DEFAULT_TOL,
    hold_steps: int = 50,
    vectorized: bool = True,
) -> BasinResult:
    r"""Map the initial (θ, θ̇) from which ``policy`` reaches the upright target and stays.

    Every grid state ``[0, 0, θ, θ̇]`` is simulated for ``steps`` steps of
    ``params.dt``. A state *succeeds* if

    1. the cart never leaves the track, :math:`|x_k| \le` ``params.x_threshold``
       for all k (pass ``params.replace(x_threshold=...)`` for another track), and
    2. each of the last ``hold_steps`` + 1 states is within ``tol`` of the target:
       :math:`|x| \le t_1`, :math:`|\dot x| \le t_2`,
       :math:`|\mathrm{wrap}(\theta)| \le t_3`, :math:`|\dot\theta| \le t_4`
       (the angle is wrapped, so a pole that swings over and balances counts).

    Parameters
    ----------
    policy : callable
        With ``vectorized=True``: ``states (..., 4) -> forces (...)`` (N), e.g.
        :func:`cartpole_course.linear_policy`. With ``vectorized=False``: a
        per-state policy ``state (4,) -> float``, e.g. an
        :class:`cartpole_course.mpc.MPCController`; it is called in a Python
        loop, state by state at every step, and skipped (force 0) for states
        already off the track. Use a coarse grid then (seconds per state).
    theta_grid : array_like, shape (m,)
        Initial angles (rad, 0 = upright).
    theta_dot_grid : array_like, shape (k,)
        Initial angular rates (rad/s).
    params : CartPoleParams
        Physics, ``dt`` and the track half-length ``x_threshold``.
    steps : int
        Simulated steps (500 = 10 s at 50 Hz).
    force_limit : float, optional
        Actuator limit (N): forces are clamped to ±``force_limit``.
    tol : float or array_like, shape (4,)
        Tolerances on ``|x| (m), |x_dot| (m/s), |theta| (rad), |theta_dot| (rad/s)``.
    hold_steps : int
        How many final steps the state must stay within ``tol`` (50 = 1 s).
    vectorized : bool
        Whether ``policy`` takes the whole batch (see ``policy``).

    Returns
    -------
    BasinResult
        The success grid, shape (m, k), and the area fraction.

    Notes
    -----
    Memory: the rollout keeps every state, ``(steps + 1) m k 4`` floats
    (163 MB for 101 x 101 x 500).
    """
    check_params(params)
    th = _grid(theta_grid, "theta_grid")
    om = _grid(theta_dot_grid, "theta_dot_grid")
    if not callable(policy):
        raise TypeError(f"policy must be callable, got {type(policy).__name__}")
    for name, val, low in (("steps", steps, 1), ("hold_steps", hold_steps, 0)):
        integer(val, name, low, type_error=TypeError)
    if hold_steps > steps:
        raise ValueError(f"hold_steps must be <= steps, got hold_steps={hold_steps}, steps={steps}")
    t = tolerances(tol)
    T, O = np.meshgrid(th, om, indexing="ij")
    state0 = np.stack([np.zeros_like(T), np.zeros_like(T), T, O], axis=-1)
    batch_policy = policy if vectorized else _one_by_one(policy, params.x_threshold)
    start = time.perf_counter()
    roll = simulate(batch_policy, state0, int(steps), params, force_limit=force_limit)
    elapsed = time.perf_counter() - start
    tail = roll.states[-(hold_steps + 1):]
    err = np.abs(np.stack([tail[..., 0], tail[..., 1], wrap_angle(tail[..., 2]), tail[..., 3]], -1))
    success = ~roll.left_track & np.all(err <= t, axis=(0, -1))
    return BasinResult(
        theta_grid=th, theta_dot_grid=om, success=success, left_track=roll.left_track,
        final_states=roll.states[-1], area_fraction=float(success.mean()), steps=int(steps),
        hold_steps=int(hold_steps), tol=t, force_limit=force_limit, elapsed=elapsed,
    )


def plot_basin(result: BasinResult, ax=None, color="tab:blue", label=None):
    """Filled contour of a basin (θ on the horizontal axis, θ̇ on the vertical).

    Parameters
    ----------
    result : BasinResult
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    color : str
        Fill colour of the basin.
    label : str, optional
        Title; default states the area fraction.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    if not isinstance(result, BasinResult):
        raise TypeError(f"result must be a BasinResult, got {type(result).__name__}")
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    z = result.success.T.astype(float)
    if z.shape[0] > 1 and z.shape[1] > 1:
        ax.contourf(result.theta_grid, result.theta_dot_grid, z, levels=[-0.5, 0.5, 1.5],
                    cmap=ListedColormap(["white", color]))
        ax.contour(result.theta_grid, result.theta_dot_grid, z, levels=[0.5], colors=color)
    ax.set_xlabel(r"initial $\theta$ (rad)")
    ax.set_ylabel(r"initial $\dot\theta$ (rad/s)")
    ax.set_title(label if label is not None else f"basin: {100 * result.area_fraction:.1f}% of the grid")
    return ax
