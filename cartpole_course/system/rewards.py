r"""The reward functions of the lab reports, batched over arrays of transitions.

Every reward is a plain function ``reward(state, action, next_state, **params)``
of arrays with any leading (batch) shape:

* ``state``, ``next_state`` : ndarray, shape (..., 4), float64,
  ``[x (m), x_dot (m/s), theta (rad, 0 = upright), theta_dot (rad/s)]``,
  the state before and after the step (not the float32 observation);
* ``action`` : ndarray, shape (...), the index of the action taken;

and returns a float64 array of shape (...). Unless said otherwise a reward is a
function of ``next_state``, the state the step reaches (the state the reports'
code receives back from ``env.step``).

The slide reward of report ``002`` needs one more input, the checkpoint the cart
is heading for; its switching state is explicit (:class:`SlideReward`).

:func:`get_reward` builds a :class:`Reward` from a name, for example
``get_reward("balance", x0=-1.0)``; :data:`REWARDS` lists the names. A
:class:`Reward` is the one reward protocol of the course: a
:class:`~cartpole_course.task.CartPoleTask` holds one, and both the single
environment (:class:`~cartpole_course.envs.CartPoleEnv`) and the vector
environment (:class:`~cartpole_course.rl.CartPoleVecEnv`) call it, batched.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import positive_real

__all__ = [
    "REWARDS",
    "Reward",
    "SlideReward",
    "balance_reward",
    "biased_reward",
    "blog_ac_reward",
    "default_reward",
    "get_reward",
    "oscillation_reward",
    "oscillation_v2_reward",
    "slide_reward",
]


# ------------------------------------------------------------- the functions
def default_reward(state, action, next_state):
    """Gymnasium's reward: +1 for every step, the terminating step included.

    Returns
    -------
    ndarray, shape (...)
        Ones, one per transition.
    """
    return np.ones(np.shape(next_state)[:-1])


def balance_reward(state, action, next_state, *, x0=0.0):
    r"""Balance the pole with the cart at ``x0`` (report ``001``, Algorithm 1).

    .. math::

        r = 1 - 0.5\,|x - x_0| - |\theta| - 0.1\,|\dot x|

    evaluated at ``next_state``.

    Parameters
    ----------
    x0 : float
        Target cart position (m). The report trains ``x0 = 0`` and ``x0 = -1``.
    """
    s = np.asarray(next_state, dtype=np.float64)
    return 1.0 - 0.5 * np.abs(s[..., 0] - x0) - np.abs(s[..., 2]) - 0.1 * np.abs(s[..., 1])


def oscillation_reward(state, action, next_state):
    r"""Move the cart back and forth fast, pole up (report ``001``, Algorithm 2).

    The only reward that uses the previous state: it pays for a reversal of the
    cart's velocity between ``state`` and ``next_state``. With ``x, \dot x,
    \theta`` from ``next_state`` and :math:`\dot x^-` from ``state``:

    .. math::

        r = -\,c_\theta |\theta| + d + |\dot x| - e, \qquad
        c_\theta = \begin{cases} 2 & |\theta| > 0.1 \\ 1 & \text{otherwise}\end{cases},

        d = \begin{cases} 1 & \dot x^- \dot x < 0 \text{ (the sign flipped)} \\
                          0.1 & \text{otherwise} \end{cases}, \qquad
        e = \begin{cases} 3(|x| - 2) & |x| > 2 \\ 0 & \text{otherwise.} \end{cases}

    A velocity that is exactly zero before or after is not a reversal.
    """
    prev = np.asarray(state, dtype=np.float64)
    s = np.asarray(next_state, dtype=np.float64)
    x, v, theta = s[..., 0], s[..., 1], s[..., 2]
    abs_theta = np.abs(theta)
    angle_penalty = np.where(abs_theta > 0.1, 2.0, 1.0) * abs_theta
    reversed_ = prev[..., 1] * v < 0.0  # strictly opposite signs
    direction = np.where(reversed_, 1.0, 0.1)
    edge = np.where(np.abs(x) > 2.0, 3.0 * (np.abs(x) - 2.0), 0.0)
    return direction + np.abs(v) - angle_penalty - edge


def oscillation_v2_reward(state, action, next_state):
    r"""Stay up and move fast (report ``001``, Algorithm 3, "v2"): :math:`r = 1 + |\dot x|`."""
    s = np.asarray(next_state, dtype=np.float64)
    return 1.0 + np.abs(s[..., 1])


def biased_reward(state, action, next_state, *, c=1.0):
    r"""Keep the cart near ``x = c`` (report ``002``, Eq. 2).

    .. math::

        r = 1 + |C| - |x - C| + 5 \cdot \mathbb{1}\{|x - C| \le 0.05\}

    evaluated at ``next_state`` (the report writes :math:`R_{t+1}(x_t; C)`).

    Parameters
    ----------
    c : float
        The target C (m), with \|C\| < 2.4 (inside the track). The report leaves
        C to the reader; 1.0 is our default.
    """
    s = np.asarray(next_state, dtype=np.float64)
    dist = np.abs(s[..., 0] - c)
    return 1.0 + abs(c) - dist + np.where(dist <= 0.05, 5.0, 0.0)


def slide_reward(state, action, next_state, *, checkpoint, tolerance=0.05):
    r"""Slide between the checkpoints (report ``002``, Eq. 3), given the current checkpoint.

    .. math::

        r = 4 - |C_k - x| + \mathbb{1}\{|\dot x| > 0.5\}
            - 100 \cdot \mathbb{1}\{|x| > 2.2\}
            + 500 \cdot \mathbb{1}\{|C_k - x| \le 0.05\}

    evaluated at ``next_state``. Which checkpoint :math:`C_k` is current is the
    state of :class:`SlideReward`; this function only evaluates the formula.

    Parameters
    ----------
    checkpoint : float or ndarray, shape (...)
        :math:`C_k` (m) for each transition.
    tolerance : float
        The 0.05 (m) of Eq. 3: how close counts as reaching the checkpoint.
    """
    s = np.asarray(next_state, dtype=np.float64)
    x, v = s[..., 0], s[..., 1]
    dist = np.abs(np.asarray(checkpoint, dtype=np.float64) - x)
    return (
        4.0
        - dist
        + np.where(np.abs(v) > 0.5, 1.0, 0.0)
        - np.where(np.abs(x) > 2.2, 100.0, 0.0)
        + np.where(dist <= tolerance, 500.0, 0.0)
    )


def blog_ac_reward(state, action, next_state, *, x_max=4.8):
    r"""Stay near the middle with the pole up: the actor-critic blog post's reward (seed ``000``).

    .. math::

        r = \frac{x_\max^2 - x^2}{100} + (1 + \cos\theta)
        \quad\text{if } |x| \le x_\max, \qquad r = 0 \text{ otherwise,}

    evaluated at ``next_state``. It lies in [0, x_max²/100 + 2] (2.2304 for
    x_max = 4.8): 2 when upright, 0 when hanging down, and there is no bound on
    θ, so a pole that turns over keeps being paid by its cosine.

    Parameters
    ----------
    x_max : float
        Half-width of the track (m), the blog's Δx_max = 4.8; a cart beyond it
        earns 0.
    """
    s = np.asarray(next_state, dtype=np.float64)
    x, theta = s[..., 0], s[..., 2]
    r = (x_max * x_max - x * x) / 100.0 + (1.0 + np.cos(theta))
    return np.where(np.abs(x) <= x_max, r, 0.0)


def _blog_ac(x_max=4.8):
    x_max = _number(x_max, "x_max")
    if x_max <= 0:
        raise ValueError(f"blog_ac reward: x_max must be > 0 (m), got {x_max!r}")
    return Reward("blog_ac", blog_ac_reward, x_max=x_max)


# ------------------------------------------------------- what the envs take
class Reward:
    """A named, batched reward as the environments use it.

    Parameters
    ----------
    name : str
        Shown in errors and results.
    fn : callable
        ``fn(state, action, next_state, **params) -> ndarray`` (see the module).
    **params
        Keyword parameters passed to ``fn`` (for example ``x0=-1.0``).

    Notes
    -----
    The environments call ``reward.step(state, action, next_state, memory)`` and
    keep ``memory`` for it, one entry per environment; :meth:`reset` gives the
    memory of fresh episodes. A stateless reward has ``memory = None``.
    :attr:`n_extra_obs` features, from :meth:`extras`, are appended to the
    observation (0 here).
    """

    n_extra_obs = 0

    def __init__(self, name: str, fn, **params):
        if not callable(fn):
            raise TypeError(f"fn must be callable (state, action, next_state) -> reward, got {type(fn).__name__}")
        self.name = str(name)
        self.fn = fn
        self.params = dict(params)

    def __repr__(self):
        args = "".join(f", {k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({self.name!r}{args})"

    def __eq__(self, other):
        return (type(self) is type(other) and self.name == other.name and self.fn is other.fn
                and self.params == other.params)

    def __hash__(self):
        return hash((type(self), self.name, self.fn, tuple(sorted(self.params.items()))))

    def __call__(self, state, action, next_state):
        """The reward of a batch of transitions, shape (...)."""
        return self.fn(state, action, next_state, **self.params)

    def reset(self, n: int):
        """Memory of ``n`` fresh episodes (None: this reward keeps none)."""
        return None

    def step(self, state, action, next_state, memory):
        """``(reward, new_memory)`` for a batch of N transitions with their memory."""
        return self._numbers(self(state, action, next_state)), memory

    def _numbers(self, value) -> np.ndarray:
        try:
            r = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"the reward {self.name!r} must return numbers, got {type(value).__name__}") from None
        if not np.all(np.isfinite(r)):
            raise ValueError(f"the reward {self.name!r} returned a non-finite value (NaN or inf)")
        return r

    def extras(self, memory):
        """Observation features, shape (N, n_extra_obs), float32 (None: none)."""
        return None


class SlideReward(Reward):
    """The slide task of report ``002``: Eq. 3 with alternating checkpoints.

    Parameters
    ----------
    checkpoints : sequence of float
        Checkpoint positions (m), visited in turn; default ``(-1.8, 1.8)``, left
        first. The report's index :math:`k` is ``memory`` here (0-based).
    tolerance : float
        A checkpoint is reached when \\|C_k - x\\| <= ``tolerance`` (m), the
        0.05 of Eq. 3.

    Notes
    -----
    The memory is an int array ``k`` of shape (N,): the checkpoint each
    environment heads for, 0 at every reset. A step that reaches checkpoint
    ``k`` is paid Eq. 3 with ``C_k`` (the +500 included), and ``k`` moves on to
    the next checkpoint for the following steps.

    The observation gets a one-hot code of ``k`` (:attr:`n_extra_obs` = number
    of checkpoints): with the default checkpoints ``[1, 0]`` means "go left"
    (to -1.8), as in the report, and ``[0, 1]`` "go right". The code in an
    observation is the one after the step's switch: the target from now on.
    """

    def __init__(self, checkpoints=(-1.8, 1.8), tolerance=0.05):
        try:
            cps = np.asarray(checkpoints, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"checkpoints must be a sequence of positions (m), got {checkpoints!r}") from None
        if cps.ndim != 1 or cps.size < 2 or not np.all(np.isfinite(cps)):
            raise ValueError(f"checkpoints must be at least two finite positions (m), got {checkpoints!r}")
        positive_real(tolerance, "tolerance", note="m")
        super().__init__("slide", slide_reward)
        self.checkpoints = cps
        self.tolerance = float(tolerance)
        self.params = {"checkpoints": tuple(cps.tolist()), "tolerance": self.tolerance}
        self.n_extra_obs = cps.size

    def __call__(self, state, action, next_state, checkpoint_index=0):
        """Eq. 3 for transitions heading for checkpoint(s) ``checkpoint_index``."""
        c = self.checkpoints[np.asarray(checkpoint_index)]
        return slide_reward(state, action, next_state, checkpoint=c, tolerance=self.tolerance)

    def reset(self, n: int):
        return np.zeros(n, dtype=np.int64)

    def reached(self, next_state, memory):
        """Whether each transition reaches its current checkpoint, shape (N,) bool."""
        x = np.asarray(next_state, dtype=np.float64)[..., 0]
        return np.abs(self.checkpoints[memory] - x) <= self.tolerance

    def step(self, state, action, next_state, memory):
        c = self.checkpoints[memory]
        reward = slide_reward(state, action, next_state, checkpoint=c, tolerance=self.tolerance)
        hit = self.reached(next_state, memory)  # the test of Eq. 3's +500: bonus and switch agree
        return reward, np.where(hit, (memory + 1) % self.checkpoints.size, memory)

    def extras(self, memory):
        out = np.zeros((np.shape(memory)[0], self.n_extra_obs), dtype=np.float32)
        out[np.arange(out.shape[0]), memory] = 1.0
        return out


def _balance(x0=0.0):
    return Reward("balance", balance_reward, x0=_number(x0, "x0"))


def _biased(c=1.0):
    c = _number(c, "c")
    if not abs(c) < 2.4:
        raise ValueError(f"biased reward: c must be inside the track, |c| < 2.4 m, got {c!r}")
    return Reward("biased", biased_reward, c=c)


def _number(value, name):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


_REGISTRY = {
    "default": lambda: Reward("default", default_reward),
    "balance": _balance,
    "oscillation": lambda: Reward("oscillation", oscillation_reward),
    "oscillation_v2": lambda: Reward("oscillation_v2", oscillation_v2_reward),
    "biased": _biased,
    "slide": SlideReward,
    "blog_ac": _blog_ac,
}

#: Names that :func:`get_reward` knows.
REWARDS = tuple(_REGISTRY)


def get_reward(name, **params) -> Reward:
    """The reward called ``name``, with its parameters.

    Parameters
    ----------
    name : str or Reward
        One of :data:`REWARDS`: ``"default"`` (+1 a step), ``"balance"``
        (``x0=0.0``), ``"oscillation"``, ``"oscillation_v2"``, ``"biased"``
        (``c=1.0``), ``"slide"`` (``checkpoints=(-1.8, 1.8)``,
        ``tolerance=0.05``), ``"blog_ac"`` (``x_max=4.8``; the actor-critic
        blog post's reward). A :class:`Reward` is returned as it is.
    **params
        The reward's parameters.

    Returns
    -------
    Reward

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    TypeError
        For a parameter the reward does not take.

    Examples
    --------
    >>> get_reward("balance", x0=-1.0)
    Reward('balance', x0=-1.0)
    """
    if isinstance(name, Reward):
        if params:
            raise TypeError(f"parameters {sorted(params)} given with a Reward object {name!r}")
        return name
    if not isinstance(name, str):
        raise TypeError(f"reward must be a name (str) or a Reward, got {type(name).__name__}")
    if name not in _REGISTRY:
        known = ", ".join(repr(k) for k in REWARDS)
        raise ValueError(f"unknown reward {name!r}; known rewards: {known}")
    try:
        return _REGISTRY[name](**params)
    except TypeError as exc:
        if "unexpected keyword" in str(exc) or "positional argument" in str(exc):
            raise TypeError(f"reward {name!r} does not take parameters {sorted(params)}: {exc}") from None
        raise


def as_reward(reward) -> Reward:
    """A :class:`Reward` from a name, a Reward or a plain callable ``fn(state, action, next_state)``."""
    if reward is None:
        return get_reward("default")
    if isinstance(reward, (str, Reward)):
        return get_reward(reward)
    if callable(reward):
        return Reward(getattr(reward, "__name__", "custom"), reward)
    raise TypeError(f"reward must be a name, a Reward or a callable, got {type(reward).__name__}")
