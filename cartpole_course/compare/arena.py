r"""The one harness of Part IV: every contestant on the same plant, from the same states.

A :class:`Plant` is the simulator (the course's one physics,
:func:`cartpole_course.step_unchecked`) with its actuator and the
disturbances of the robustness tests; a :class:`Trial` is a set of episodes:
their initial states, their length, when they end and what counts as a
success. :func:`run` plays one contestant through one trial on one plant:

.. code-block:: text

    for t in 0 .. steps - 1:
        o_t = s_t + noise_t                       # what the contestant observes
        F_t = clip(decide(o_t, u_t), ±F_max)      # the actuator's force
        s_{t+1} = step(s_t, F_t + push)           # the push is a disturbance, not the actuator
        end the episode if |x| > x_limit or |θ| > theta_limit (the state is held there)

Episode ``e`` of a trial is keyed on ``(seed, e)``, as in
:func:`cartpole_course.rl.evaluate_policies`: its action uniforms are
``numpy.random.default_rng((seed, e))``'s numbers (the t-th one at step t),
its sensor noise comes from ``default_rng((seed, e, 1))``. Every contestant
meets the same states, uniforms and noise (common random numbers), and an
episode's result does not depend on the other episodes run with it.

With Gymnasium's thresholds and reset distribution (:func:`balance_trial`) a
discrete-action contestant's lengths are exactly those of
:func:`cartpole_course.rl.evaluate_policies` (``tests/test_compare_arena.py``
proves it); with ``theta_limit = inf`` and the ``"hold"`` rule a trial is
:func:`cartpole_course.basins.basin_of_attraction`'s map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .._validate import integer, positive_real, tolerances
from ..control.basins import DEFAULT_TOL
from ..params import CartPoleParams
from ..system.physics import step_unchecked
from ..system.simulate import wrap_angle
from ..system.task import CartPoleTask

__all__ = ["CENTRE_BAND", "UPRIGHT_TOL", "Episodes", "Plant", "Trial", "balance_trial", "grid_trial", "run",
           "swingup_trial"]

#: "Time near the centre" counts the states with \|x\| at most this (m).
CENTRE_BAND = 0.25
#: "Upright" for the swing-up's time to upright: \|wrap(θ)\| below this (rad), as :func:`cartpole_course.upright_time`.
UPRIGHT_TOL = 0.05
#: The plant's default actuator: Gymnasium's force magnitude (N), the force of every discrete action.
F_MAX = 10.0


@dataclass(frozen=True)
class Plant:
    """The simulator the contestants act on.

    Parameters
    ----------
    params : CartPoleParams
        Physics, time step and integrator (default Gymnasium's ``CartPole-v1``).
    force_limit : float or None
        The actuator: forces are clipped to ±``force_limit`` (N); None: no limit.
    sensor_noise : float
        Standard deviation of the Gaussian noise added to each observed state
        component (m, m/s, rad, rad/s); 0: exact observations.
    push : float
        A constant force on the cart (N, towards +x), added after the actuator.
    """

    params: CartPoleParams = field(default_factory=CartPoleParams)
    force_limit: float | None = F_MAX
    sensor_noise: float = 0.0
    push: float = 0.0

    def __post_init__(self):
        if not isinstance(self.params, CartPoleParams):
            raise TypeError(f"params must be a CartPoleParams, got {type(self.params).__name__}")
        object.__setattr__(self, "force_limit", positive_real(self.force_limit, "force_limit", allow=(None,), note="N"))
        for name in ("sensor_noise", "push"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise TypeError(f"{name} must be a finite number, got {v!r}")
            if name == "sensor_noise" and v < 0:
                raise ValueError(f"sensor_noise must be >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))

    def replace(self, **changes) -> "Plant":
        """A copy with some fields changed (validated again); physical fields by name go to ``params``."""
        own = {f.name for f in fields(self)}
        physical = {k: v for k, v in changes.items() if k not in own}
        rest = {k: v for k, v in changes.items() if k in own}
        if physical:
            rest["params"] = rest.get("params", self.params).replace(**physical)
        return Plant(**{**{f.name: getattr(self, f.name) for f in fields(self)}, **rest})

    def describe(self) -> dict:
        return {"params": {f.name: getattr(self.params, f.name) for f in fields(self.params)},
                "force_limit": self.force_limit, "sensor_noise": self.sensor_noise, "push": self.push}


@dataclass(frozen=True)
class Trial:
    """A set of episodes every contestant plays.

    Attributes
    ----------
    name : str
    starts : ndarray, shape (E, 4)
        Initial states.
    steps : int
        Episode length T (steps of ``params.dt``).
    x_limit, theta_limit : float
        An episode ends when \\|x\\| > x_limit (m) or \\|θ\\| > theta_limit (rad, inf: never).
    rule : {"survive", "hold"}
        Success: ``"survive"`` the T steps (Gymnasium's balance); ``"hold"``:
        never leave the track and end with the last ``hold_steps`` + 1 states
        within ``tol`` of upright at the centre (:func:`cartpole_course.basins.basin_of_attraction`).
    seed : int
        Episode e is keyed on ``(seed, keys[e])``.
    keys : ndarray of int, shape (E,)
        The episodes' keys (0, 1, ... for a whole trial; a subset keeps its own).
    tol : ndarray, shape (4,)
        The target band, also used for the settling step.
    hold_steps : int
    """

    name: str
    starts: np.ndarray
    steps: int
    x_limit: float
    theta_limit: float
    rule: str
    seed: int
    keys: np.ndarray
    tol: np.ndarray
    hold_steps: int = 50

    def __post_init__(self):
        s = np.asarray(self.starts, dtype=np.float64)
        if s.ndim != 2 or s.shape[1] != 4:
            raise ValueError(f"starts must have shape (E, 4), got {s.shape}")
        keys = np.asarray(self.keys, dtype=np.int64)
        if keys.shape != (s.shape[0],):
            raise ValueError(f"keys must have shape ({s.shape[0]},), one per start, got {keys.shape}")
        if self.rule not in ("survive", "hold"):
            raise ValueError(f"rule must be 'survive' or 'hold', got {self.rule!r}")
        integer(self.steps, "steps", 1)
        integer(self.hold_steps, "hold_steps", 0, self.steps, what=f"an integer in [0, steps] = [0, {self.steps}]")
        for name in ("x_limit", "theta_limit"):
            positive_real(getattr(self, name), name, allow=(math.inf,), note="inf: no limit")
        if not np.all(np.isfinite(s)):
            raise ValueError("starts must be finite, got NaN or inf")
        object.__setattr__(self, "starts", s)
        object.__setattr__(self, "keys", keys)
        object.__setattr__(self, "tol", tolerances(self.tol))
        object.__setattr__(self, "steps", int(self.steps))

    @property
    def n_episodes(self) -> int:
        return self.starts.shape[0]

    def subset(self, index) -> "Trial":
        """The episodes ``index`` (an int array or a slice), with their own keys: each scores as in the whole."""
        idx = np.arange(self.n_episodes)[index]
        return Trial(self.name, self.starts[idx], self.steps, self.x_limit, self.theta_limit, self.rule,
                     self.seed, self.keys[idx], self.tol, self.hold_steps)

    def uniforms(self) -> np.ndarray:
        """The action uniforms, shape (E, T): row e is ``default_rng((seed, key_e)).random(T)``."""
        return np.stack([np.random.default_rng((self.seed, int(k))).random(self.steps) for k in self.keys])

    def noise(self) -> np.ndarray:
        """Standard normal sensor noise, shape (T, E, 4): episode e's from ``default_rng((seed, key_e, 1))``."""
        return np.stack([np.random.default_rng((self.seed, int(k), 1)).standard_normal((self.steps, 4))
                         for k in self.keys], axis=1)


def _reset_states(n, seed, bounds):
    """Where ``reset(seed=seed + e)`` starts the course's environment, for e < n (Gymnasium's draw)."""
    from ..rl import CartPoleVecEnv

    env = CartPoleVecEnv(n, reset_bounds=bounds, autoreset_mode="disabled")
    env.reset(seed=[seed + e for e in range(n)])
    return env.state.copy()


def balance_trial(n: int = 1000, seed: int | None = None, bounds=(-0.05, 0.05), steps: int = 500,
                  params: CartPoleParams | None = None, name: str = "balance") -> Trial:
    """Balance from ``n`` seeded starts: episode e starts where ``reset(seed=seed + e)`` does.

    Gymnasium's ``CartPole-v1`` with ``bounds=(-0.05, 0.05)``: 500 steps, ends at
    \\|x\\| > 2.4 m or \\|θ\\| > 12°; success is surviving all ``steps``. ``seed``
    defaults to :data:`cartpole_course.rl.TEST_SEED`; ``bounds`` as
    :class:`~cartpole_course.CartPoleTask`'s ``reset_bounds``.
    """
    from ..rl import TEST_SEED

    seed = TEST_SEED if seed is None else int(seed)
    p = CartPoleParams() if params is None else params
    return Trial(name, _reset_states(n, seed, bounds), steps, p.x_threshold, p.theta_threshold, "survive",
                 seed, np.arange(n), DEFAULT_TOL, min(50, steps))


def grid_trial(theta_grid, theta_dot_grid, steps: int = 500, seed: int | None = None,
               params: CartPoleParams | None = None, name: str = "basin") -> Trial:
    """The basin map's grid: starts ``[0, 0, θ_i, θ̇_j]`` (``indexing="ij"``, flattened), no angle limit.

    Success is :func:`cartpole_course.basins.basin_of_attraction`'s: the cart
    stays on the track and the last second is within ``DEFAULT_TOL`` of upright.
    """
    from ..rl import TEST_SEED

    th, om = np.asarray(theta_grid, dtype=float), np.asarray(theta_dot_grid, dtype=float)
    T, O = np.meshgrid(th, om, indexing="ij")
    starts = np.stack([np.zeros(T.size), np.zeros(T.size), T.ravel(), O.ravel()], axis=-1)
    p = CartPoleParams() if params is None else params
    return Trial(name, starts, steps, p.x_threshold, math.inf, "hold", TEST_SEED if seed is None else int(seed),
                 np.arange(T.size), DEFAULT_TOL, min(50, steps))


def swingup_trial(n: int = 100, seed: int | None = None, steps: int = 500, params: CartPoleParams | None = None,
                  name: str = "swing-up") -> Trial:
    """Swing-up from hanging: ``[0, 0, π, 0]`` plus Gymnasium's reset offsets, no angle limit, the "hold" rule."""
    from ..rl import TEST_SEED

    seed = TEST_SEED if seed is None else int(seed)
    p = CartPoleParams() if params is None else params
    starts = _reset_states(n, seed, (-0.05, 0.05)) + np.array([0.0, 0.0, math.pi, 0.0])
    return Trial(name, starts, steps, p.x_threshold, math.inf, "hold", seed, np.arange(n), DEFAULT_TOL, min(50, steps))


@dataclass
class Episodes:
    """One contestant's episodes of one trial: arrays of shape (M, E), members × episodes.

    Attributes
    ----------
    lengths : int
        Steps played (the failing step included).
    failed : bool
        The episode ended early (\\|x\\| or \\|θ\\| beyond its limit).
    success : bool
        By the trial's rule.
    settle_step : int
        First step from which the state stays within the trial's band to the end
        of a full-length episode (:func:`cartpole_course.settling_step`); -1 if never.
    upright_step : int
        First step from which \\|wrap(θ)\\| < :data:`UPRIGHT_TOL` to the end of a full-length
        episode (:func:`cartpole_course.upright_time` / dt); -1 if never.
    peak_force, rms_force : float
        Max and root-mean-square of \\|F\\| (N) over the steps played (actuator only).
    centre_fraction : float
        Fraction of the states after each step played with \\|x\\| ≤ :data:`CENTRE_BAND`.
    states : ndarray, shape (T + 1, M, E, 4) or None
        With ``record=True``.
    forces : ndarray, shape (T, M, E) or None
    """

    trial: str
    lengths: np.ndarray
    failed: np.ndarray
    success: np.ndarray
    settle_step: np.ndarray
    upright_step: np.ndarray
    peak_force: np.ndarray
    rms_force: np.ndarray
    centre_fraction: np.ndarray
    states: np.ndarray | None = None
    forces: np.ndarray | None = None

    ARRAYS = ("lengths", "failed", "success", "settle_step", "upright_step", "peak_force", "rms_force",
              "centre_fraction")

    def arrays(self) -> dict:
        return {k: getattr(self, k) for k in self.ARRAYS}


def _outside(s, tol):
    return ((np.abs(s[..., 0]) > tol[0]) | (np.abs(s[..., 1]) > tol[1])
            | (np.abs(wrap_angle(s[..., 2])) > tol[2]) | (np.abs(s[..., 3]) > tol[3]))


def run(contestant, trial: Trial, plant: Plant | None = None, record: bool = False) -> Episodes:
    """Play ``contestant`` (see :mod:`cartpole_course.compare.protocol`) through ``trial`` on ``plant``.

    Parameters
    ----------
    contestant : Contestant, ForcePolicy or ActionPolicy
    trial : Trial
    plant : Plant, optional
        Default :class:`Plant` (Gymnasium's cart-pole, ±10 N).
    record : bool
        Keep every state and force (memory: (T + 1) M E 4 floats).

    Returns
    -------
    Episodes

    Raises
    ------
    ValueError
        If the contestant returns forces of the wrong shape, or NaN for a running episode.
    """
    import contextlib
    import sys

    plant = Plant() if plant is None else plant
    if not isinstance(trial, Trial):
        raise TypeError(f"trial must be a Trial, got {type(trial).__name__}")
    M, E, T = contestant.members, trial.n_episodes, trial.steps
    p, limit, push = plant.params, plant.force_limit, plant.push
    if getattr(contestant, "ideal_actuator", False):
        limit = None
    s = np.repeat(trial.starts[None], M, axis=0)
    U = trial.uniforms() if getattr(contestant, "stochastic", False) else np.zeros((E, T))
    noise = trial.noise() * plant.sensor_noise if plant.sensor_noise > 0 else None
    active = np.ones((M, E), dtype=bool)
    lengths = np.zeros((M, E), dtype=np.int64)
    failed = np.zeros((M, E), dtype=bool)
    last_out = np.where(_outside(s, trial.tol), 0, -1)
    last_tilted = np.where(np.abs(wrap_angle(s[..., 2])) < UPRIGHT_TOL, -1, 0)
    peak, sumsq = np.zeros((M, E)), np.zeros((M, E))
    centre = np.zeros((M, E), dtype=np.int64)
    states = forces = None
    if record:
        states = np.empty((T + 1, M, E, 4))
        states[0] = s
        forces = np.zeros((T, M, E))
    contestant.reset(E)
    # torch is pinned to one thread while it plays (a force policy never loads torch: nothing to pin)
    if "torch" in sys.modules:
        from ..rl.runtime import torch_threads

        pinned = torch_threads(1)
    else:
        pinned = contextlib.nullcontext()
    # the episode's end is the task's (written once, in CartPoleTask.terminated), with the trial's limits
    terminated = CartPoleTask(params=p, x_limit=trial.x_limit, theta_limit=trial.theta_limit,
                              max_episode_steps=None).terminated
    with pinned:
        for t in range(T):
            obs = s if noise is None else s + noise[t][None]
            f = np.asarray(contestant.decide(obs, U[:, t], active), dtype=np.float64)
            if f.shape != (M, E):
                raise ValueError(f"{getattr(contestant, 'name', 'the contestant')} returned forces of shape "
                                 f"{f.shape}; expected (members, episodes) = ({M}, {E})")
            if not np.all(np.isfinite(f[active])):
                raise ValueError(f"{getattr(contestant, 'name', 'the contestant')} returned NaN or inf at step {t}")
            if limit is not None:
                f = np.clip(f, -limit, limit)
            f = np.where(active, f, 0.0)
            s_next = step_unchecked(s, f + push if push else f, p)
            s_next = np.where(active[..., None], s_next, s)
            lengths += active
            peak = np.where(active, np.maximum(peak, np.abs(f)), peak)
            sumsq += f * f
            centre += active & (np.abs(s_next[..., 0]) <= CENTRE_BAND)
            last_out = np.where(active & _outside(s_next, trial.tol), t + 1, last_out)
            last_tilted = np.where(active & ~(np.abs(wrap_angle(s_next[..., 2])) < UPRIGHT_TOL), t + 1, last_tilted)
            fail = active & terminated(s_next)
            failed |= fail
            active &= ~fail
            if record:
                states[t + 1], forces[t] = s_next, f
            s = s_next
            if not active.any():
                if record:
                    states[t + 2:] = s
                break
    full = ~failed
    settle = np.where(full & (last_out < T), last_out + 1, -1)
    upright = np.where(full & (last_tilted < T), last_tilted + 1, -1)
    if trial.rule == "survive":
        success = full
    else:
        success = full & (last_out < T - trial.hold_steps)
    n = np.maximum(lengths, 1)
    return Episodes(trial.name, lengths, failed, success, settle, upright, peak, np.sqrt(sumsq / n),
                    centre / n, states, forces)
