"""Closed-loop rollouts of batches of cart-poles, and linear (LQR-style) policies.

:func:`simulate` runs a policy from many initial states at once: one call of the
physics per time step for the whole batch, so a 101 x 101 grid of initial states
for 500 steps takes well under two seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_force, as_state, check_params, integer, positive_real
from ..params import CartPoleParams
from .physics import step_unchecked

__all__ = ["simulate", "Rollout", "linear_policy", "LinearPolicy", "wrap_angle"]

_DEFAULT = CartPoleParams()


@dataclass(frozen=True)
class Rollout:
    """The result of :func:`simulate`: a batch of closed-loop trajectories.

    Attributes
    ----------
    times : ndarray, shape (steps + 1,)
        ``k * params.dt`` (s) for k = 0, ..., steps.
    states : ndarray, shape (steps + 1, ..., 4)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``; ``states[0]`` is
        the initial state. After a rollout leaves the track its state is held
        constant (see :func:`simulate`).
    forces : ndarray, shape (steps, ...)
        Force (N) applied over step k, after clamping to ±``force_limit``; 0
        once the rollout has left the track.
    left_track : ndarray of bool, shape (...)
        True where \\|x\\| exceeded ``params.x_threshold`` at some time.
    exit_step : ndarray of int, shape (...)
        Index k of the first state with \\|x\\| > ``x_threshold``, or -1 if none.
    """

    times: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    left_track: np.ndarray
    exit_step: np.ndarray


def _policy_force(policy, s, batch, active) -> np.ndarray:
    """Call the policy and check its output; returns float64 of shape ``batch``."""
    out = policy(s)
    try:
        arr = np.asarray(out, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"policy must return numbers, got {type(out).__name__} for states of shape {s.shape}"
        ) from exc
    if arr.ndim == len(batch) + 1 and arr.shape[-1] == 1:
        arr = arr[..., 0]
    try:
        arr = np.broadcast_to(arr, batch)
    except ValueError:
        raise ValueError(
            f"policy must return forces of shape {batch} (or {batch + (1,)}) for states of "
            f"shape {s.shape}, got shape {np.shape(out)}"
        ) from None
    bad = ~np.isfinite(arr)
    if active is not None:
        bad &= active
    if bad.any():
        raise ValueError(
            f"policy returned NaN or inf for {int(bad.sum())} state(s), e.g. for state "
            f"{s[bad][0] if batch else s}"
        )
    return arr


def simulate(policy, state0, steps, params: CartPoleParams = _DEFAULT, force_limit=None) -> Rollout:
    r"""Run a state-feedback policy from a batch of initial states.

    At each step k the force is :math:`F_k = \mathrm{clip}(\pi(s_k), -F_{max}, F_{max})`
    and :math:`s_{k+1} = \mathrm{step}(s_k, F_k)` with ``params.integrator``.

    Parameters
    ----------
    policy : callable
        ``policy(states) -> forces``: states of shape (..., 4) in, forces (N) of
        shape (...) or (..., 1) out, for the whole batch at once (use numpy, not a
        Python loop). A scalar output is broadcast to the batch.
    state0 : array_like, shape (4,) or (..., 4)
        Initial state(s) ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
    steps : int
        Number of time steps (>= 0); the rollout lasts ``steps * params.dt`` s.
    params : CartPoleParams
        Physics, time step and ``x_threshold``.
    force_limit : float, optional
        Clamp forces to ±``force_limit`` (N), the actuator limit.

    Returns
    -------
    Rollout
        ``states`` (steps + 1, ..., 4), ``forces`` (steps, ...), ``times``
        (steps + 1,), ``left_track`` and ``exit_step`` (...).

    Notes
    -----
    A rollout that leaves the track (\|x\| > ``params.x_threshold``, also if its
    initial state is already off the track) is *frozen*: from then on its state is
    held at the first off-track state and its force recorded as 0. This keeps
    diverging rollouts finite (no overflow, no NaN) while the rest of the batch
    runs on, and once every rollout is frozen the policy is not called again
    (an expensive policy such as MPC stops there). ``left_track`` marks them
    and ``exit_step`` says when. The pole
    angle is not a reason to stop: a pole may fall and swing up again.

    Memory: ``states`` holds ``(steps + 1) * N * 4`` float64 numbers, 163 MB for
    a 101 x 101 grid and 500 steps.

    Examples
    --------
    >>> import numpy as np
    >>> from cartpole_course import simulate, linear_policy
    >>> policy = linear_policy([1.0, 2.0, 30.0, 5.0])
    >>> r = simulate(policy, np.zeros((3, 4)), steps=10)
    >>> r.states.shape, r.forces.shape, r.left_track.shape
    ((11, 3, 4), (10, 3), (3,))
    """
    if not callable(policy):
        raise TypeError(f"policy must be callable (states -> forces), got {type(policy).__name__}")
    check_params(params)
    s = as_state(state0, name="state0").copy()
    steps = integer(steps, "steps", 0, type_error=TypeError)
    limit = positive_real(force_limit, "force_limit", allow=(None,), type_error=TypeError)
    batch = s.shape[:-1]
    xt = params.x_threshold

    states = np.empty((steps + 1,) + s.shape)
    forces = np.empty((steps,) + batch)
    states[0] = s
    left = np.abs(s[..., 0]) > xt
    exit_step = np.where(left, 0, -1)
    any_left = bool(left.any())
    for k in range(steps):
        active = ~left if any_left else None
        f = _policy_force(policy, s, batch, active)
        if limit is not None:
            f = np.clip(f, -limit, limit)
        if any_left:
            f = np.where(left, 0.0, f)
        forces[k] = f
        s_next = step_unchecked(s, f, params)
        if any_left:
            s_next = np.where(left[..., None], s, s_next)
        newly = (np.abs(s_next[..., 0]) > xt) & ~left
        if newly.any():
            exit_step = np.where(newly, k + 1, exit_step)
            left = left | newly
            any_left = True
        states[k + 1] = s_next
        s = s_next
        if any_left and left.all():  # every rollout is frozen: no more policy calls
            states[k + 2:] = s
            forces[k + 1:] = 0.0
            break
    return Rollout(
        times=np.arange(steps + 1) * params.dt,
        states=states,
        forces=forces,
        left_track=np.asarray(left),
        exit_step=np.asarray(exit_step),
    )


# ------------------------------------------------------------ linear policies
def wrap_angle(angle):
    r"""Wrap angles (rad) into :math:`(-\pi, \pi]`.

    Angles already in :math:`(-\pi, \pi]` are returned unchanged, bit for bit.

    Parameters
    ----------
    angle : float or array_like, shape (...)

    Returns
    -------
    ndarray, shape (...)
    """
    a = np.asarray(angle, dtype=np.float64)
    outside = (a > np.pi) | (a <= -np.pi)
    if not outside.any():
        return a
    return np.where(outside, np.pi - np.mod(np.pi - a, 2 * np.pi), a)


class LinearPolicy:
    r"""The affine state feedback :math:`a = a_{ref} + K (s - s_{ref})`.

    Built by :func:`linear_policy`; call it on states of shape (..., 4) to get
    forces of shape (...). With a 5-column gain the state is augmented by a
    constant 1 (the blog's affine 5th state), :math:`a = a_{ref} + K_{1:4}(s -
    s_{ref}) + K_5`. The angle difference is wrapped into :math:`(-\pi, \pi]`.

    Attributes
    ----------
    K : ndarray, shape (4,) or (5,)
    state_ref : ndarray, shape (4,)
    force_ref : float
    """

    def __init__(self, K, state_ref, force_ref):
        self.K, self.state_ref, self.force_ref = K, state_ref, force_ref
        self._K4 = tuple(float(v) for v in K[:4])
        self._offset = force_ref + (float(K[4]) if K.shape[0] == 5 else 0.0)
        self._zero_ref = not state_ref.any()

    def __call__(self, state):
        s = np.asarray(state, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != 4:
            raise ValueError(f"state must have shape (..., 4), got shape {s.shape}")
        d = s if self._zero_ref else s - self.state_ref
        theta = d[..., 2]
        outside = (theta > np.pi) | (theta <= -np.pi)
        if outside.any():
            d = d.copy() if d is s else d
            d[..., 2] = wrap_angle(theta)
        # An explicit sum in a fixed order, not `d @ K`: BLAS rounds differently for
        # different batch sizes, and a batch must give the same forces row by row.
        k = self._K4
        a = d[..., 0] * k[0] + d[..., 1] * k[1] + d[..., 2] * k[2] + d[..., 3] * k[3]
        return a + self._offset if self._offset != 0.0 else a

    def __repr__(self):
        return (
            f"LinearPolicy(K={self.K.tolist()}, state_ref={self.state_ref.tolist()}, "
            f"force_ref={self.force_ref})"
        )


def linear_policy(K, state_ref=None, force_ref=0.0) -> LinearPolicy:
    r"""A linear (affine) state-feedback policy, for example an LQR gain.

    .. math::

        a = a_{ref} + K\,(s - s_{ref}), \qquad
        (s - s_{ref})_\theta \text{ wrapped into } (-\pi, \pi],

    in the blog's reward convention :math:`a = K s` (seed ``000``, "Cart Pole
    Controllers"); a gain from python-control's :math:`u = -Kx` enters as ``-K``.

    Parameters
    ----------
    K : array_like, shape (4,), (1, 4), (5,) or (1, 5)
        Gain (N per state unit). With 5 entries the 5th multiplies the constant
        1 of the blog's augmented (affine) state ``[s - s_ref, 1]``.
    state_ref : array_like, shape (4,), optional
        Reference state :math:`s_{ref}` (default the upright equilibrium, 0).
    force_ref : float
        Reference force :math:`a_{ref}` (N).

    Returns
    -------
    LinearPolicy
        A callable ``states (..., 4) -> forces (...)``.
    """
    try:
        k = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"K must be an array of numbers, got {type(K).__name__}") from exc
    if k.ndim == 2 and k.shape[0] == 1:
        k = k[0]
    if k.shape not in ((4,), (5,)):
        raise ValueError(f"K must have shape (4,), (1, 4), (5,) or (1, 5), got shape {np.shape(K)}")
    if not np.all(np.isfinite(k)):
        raise ValueError("K must be finite, got NaN or inf")
    ref = np.zeros(4) if state_ref is None else as_state(state_ref, name="state_ref")
    if ref.shape != (4,):
        raise ValueError(f"state_ref must have shape (4,), got shape {ref.shape}")
    a_ref = as_force(force_ref, (4,), name="force_ref")
    if a_ref.shape != ():
        raise ValueError(f"force_ref must be a scalar, got shape {a_ref.shape}")
    return LinearPolicy(k.copy(), ref.copy(), float(a_ref))
