r"""Swing-up by forward search over LQR macro-actions (the blog's "Hierarchical Cart Pole").

The blog's "Cart Pole with Actuator Limits" (seed ``000``)
turns swing-up into a coarse search problem. An action (a *macro*) runs one of
12 LQR controllers, each from an affine linearisation about a reference state,
for 1 s with :math:`|F| \le 1`; the reward is

.. math::

    R(s) = \begin{cases} \frac{1}{100}(x_{max}^2 - x^2) + 1 + \cos\theta
           & |x| \le x_{max} \\ 0 & \text{otherwise,} \end{cases}
    \qquad x_{max} = 4.8 \text{ m.}

A forward search tries every sequence of 4 macros (12⁴ = 20,736), applies the
first macro of the best one and plans again. Here the tree is simulated level
by level as one batch, sharing prefixes: 12, 144, 1,728, then 20,736 branches
of 50 steps, 1.13 M simulated steps per decision.

Choices the blog does not state, and ours: a macro's reward is the *mean* of
:math:`R` over the states after each of its 50 steps (``reward_at="mean"``;
``"end"`` uses only the state after the macro), a sequence's value is the
undiscounted sum of its macros' rewards (``gamma = 1``), and ties go to the
lowest macro index. The blog's robot is :meth:`CartPoleParams.blog`; the track
half-length during the search is ``x_max`` (the rollouts freeze outside it).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from .._validate import as_state, check_params, integer, positive_real
from ..params import CartPoleParams
from ..system.simulate import simulate, wrap_angle

__all__ = [
    "X_MAX", "MACRO_STEPS", "reference_states", "reference_gains", "search_reward", "MacroPolicy",
    "SearchDecision", "forward_search", "sequence_values_loop", "all_sequences", "SwingUpResult", "swing_up",
]

X_MAX = 4.8  #: the search's track half-length (m), as in the blog
MACRO_STEPS = 50  #: steps per macro: 1 s at 50 Hz
#: The blog's state reward weights with a 0 for the affine 5th state, and its action weight.
RS_BLOG = np.diag([-5.0, -1.0, -5.0, -1.0, 0.0])
RA_BLOG = -1.0


def reference_states() -> np.ndarray:
    """The blog's 12 reference states, in its order (index 0 here is its controller 1).

    All at rest (:math:`\\dot x = \\dot\\theta = 0`): x ∈ {−1, 0, 1} m for each
    θ ∈ {0°, −90°, 90°, 180°}, as listed in the post.

    Returns
    -------
    ndarray, shape (12, 4)
        ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
    """
    angles = np.deg2rad([0.0, -90.0, 90.0, 180.0])
    return np.array([[x, 0.0, th, 0.0] for th in angles for x in (-1.0, 0.0, 1.0)])


def reference_gains(params: CartPoleParams, references=None, Rs=RS_BLOG, Ra=RA_BLOG, horizon=1000,
                    coordinates="blog"):
    r"""Affine-LQR gains, one per reference state.

    For each reference :math:`s_r`: linearise (:func:`cartpole_course.linearize`),
    discretise with Euler and augment with the constant 5th state,
    :math:`T_s = \begin{bmatrix} I + \Delta t J_s & \Delta t (f_0 - J_s s_r) \\ 0 & 1
    \end{bmatrix}`, :math:`T_a = [\Delta t J_a; 0]`, then run the finite-horizon
    recursion (:func:`cartpole_course.lqr.finite_horizon_lqr`) for ``horizon``
    steps. :class:`MacroPolicy` applies the gain to the deviation
    :math:`[s - s_r, 1]` (angle wrapped), as the blog writes its policy.

    The blog's printed gain (:math:`K = [2.080, 3.971, 44.59, 17.50, 2.589]` at
    :math:`s_r = [1, 0.3, 0.5, 0.7]`) comes from the *absolute* augmented state
    :math:`[s, 1]`, yet its policy uses :math:`[s - s_r, 1]`. The first four
    entries are the same either way; only the constant (5th) entry differs
    (see :func:`cartpole_course.lqr.augment_affine`). ``coordinates="blog"``
    reproduces the blog (absolute-state gain on the deviation);
    ``"deviation"`` is the self-consistent LQR about :math:`s_r`. For the three
    upright references both give the same gain (the affine term is 0).

    Parameters
    ----------
    params : CartPoleParams
    references : array_like, shape (M, 4), optional
        Default :func:`reference_states`.
    Rs : array_like, shape (5, 5)
        State reward (negative semidefinite), default diag(−5, −1, −5, −1, 0).
    Ra : float
        Action reward (< 0), default −1.
    horizon : int
        Riccati steps (1000 is converged to the blog's printed digits).
    coordinates : {"blog", "deviation"}
        Which augmented system the gain is computed on (see above).

    Returns
    -------
    ndarray, shape (M, 5)
        Gains ``K`` (N per state unit; the 5th entry is a constant force).
    """
    from .lqr import affine_discrete_system, finite_horizon_lqr

    check_params(params)
    if coordinates not in ("blog", "deviation"):
        raise ValueError(f"coordinates must be 'blog' or 'deviation', got {coordinates!r}")
    frame = "absolute" if coordinates == "blog" else "deviation"
    refs = reference_states() if references is None else as_state(references, "references")
    if refs.ndim != 2:
        raise ValueError(f"references must have shape (M, 4), got shape {refs.shape}")
    gains = []
    for ref in refs:
        Ts, Ta = affine_discrete_system(params, ref, coordinates=frame)
        gains.append(np.asarray(finite_horizon_lqr(Ts, Ta, Rs, Ra, horizon)).reshape(-1))
    return np.array(gains)


def search_reward(states, x_max=X_MAX):
    """The search reward :math:`R(s)`, elementwise over a batch.

    Parameters
    ----------
    states : ndarray, shape (..., 4)
    x_max : float
        Track half-length (m); 0 reward where :math:`|x| > x_{max}`.

    Returns
    -------
    ndarray, shape (...)
        In [0, x_max²/100 + 2].
    """
    s = np.asarray(states, dtype=np.float64)
    x = s[..., 0]
    r = (x_max**2 - x**2) / 100.0 + 1.0 + np.cos(s[..., 2])
    return np.where(np.abs(x) <= x_max, r, 0.0)


class MacroPolicy:
    r"""Batch policy: branch b runs controller ``index[b]``, :math:`a = K_{i}[s - s_{r,i}, 1]`.

    Parameters
    ----------
    gains : ndarray, shape (M, 5)
    references : ndarray, shape (M, 4)
    index : ndarray of int, shape (B,)
        Controller of each branch of the batch (states of shape (B, 4)).
    """

    def __init__(self, gains, references, index):
        idx = np.asarray(index)
        self.K4, self.k5, self.ref = gains[idx, :4], gains[idx, 4], references[idx]

    def __call__(self, states):
        d = states - self.ref
        d[..., 2] = wrap_angle(d[..., 2])
        return np.einsum("bi,bi->b", d, self.K4) + self.k5


def _checked(state, params, gains, references, depth, force_limit, x_max, reward_at, gamma):
    check_params(params)
    s = as_state(state, "state")
    if s.shape != (4,):
        raise ValueError(f"state must have shape (4,), got shape {s.shape}")
    refs = reference_states() if references is None else as_state(references, "references")
    g = reference_gains(params, refs) if gains is None else np.asarray(gains, dtype=np.float64)
    if refs.ndim != 2 or g.shape != (refs.shape[0], 5):
        raise ValueError(f"gains must have shape ({refs.shape[0]}, 5) to match references, got {g.shape}")
    integer(depth, "depth", 1, 6, what="an integer in 1..6")
    for name, v in (("force_limit", force_limit), ("x_max", x_max), ("gamma", gamma)):
        positive_real(v, name)
    if reward_at not in ("mean", "end"):
        raise ValueError(f"reward_at must be 'mean' or 'end', got {reward_at!r}")
    return s, params.replace(x_threshold=float(x_max)), g, refs


def _macro(states, index, gains, refs, p, force_limit, x_max, reward_at, steps=MACRO_STEPS):
    """Run the macros ``index`` from ``states`` (B, 4): end states, rewards (B,), rollout."""
    roll = simulate(MacroPolicy(gains, refs, index), states, steps, p, force_limit=force_limit)
    after = roll.states[1:] if reward_at == "mean" else roll.states[-1:]
    return roll.states[-1], search_reward(after, x_max).mean(axis=0), roll


@dataclass(frozen=True)
class SearchDecision:
    """One decision of :func:`forward_search`.

    Attributes
    ----------
    best_index : int
        First macro of the best sequence (0-based, into the references).
    best_sequence : tuple of int
        The best sequence of ``depth`` macros.
    best_value : float
        Its value (sum of macro rewards).
    values : ndarray, shape (M,) * depth
        Value of every sequence; ``values[i, j, ...]`` starts with macro i.
    elapsed : float
        Wall time (s).
    """

    best_index: int
    best_sequence: tuple
    best_value: float
    values: np.ndarray
    elapsed: float


def forward_search(state, params=None, gains=None, references=None, depth=4, force_limit=1.0,
                   x_max=X_MAX, reward_at="mean", gamma=1.0) -> SearchDecision:
    """Exhaustive forward search over all macro sequences of length ``depth``, as one batch per level.

    Parameters
    ----------
    state : array_like, shape (4,)
        Current state ``[x (m), x_dot (m/s), theta (rad), theta_dot (rad/s)]``.
    params : CartPoleParams, optional
        Default :meth:`CartPoleParams.blog`.
    gains : ndarray, shape (M, 5), optional
        From :func:`reference_gains` (computed if omitted; pass it to save time).
    references : ndarray, shape (M, 4), optional
        Default :func:`reference_states`.
    depth : int
        Macros per sequence (1..6); M**depth sequences.
    force_limit : float
        Actuator limit (N).
    x_max : float
        Track half-length for the reward and the rollouts (m).
    reward_at : {"mean", "end"}
        Macro reward: mean over its steps, or at its final state.
    gamma : float
        Discount per macro.

    Returns
    -------
    SearchDecision
    """
    params = CartPoleParams.blog() if params is None else params
    s, p, g, refs = _checked(state, params, gains, references, depth, force_limit, x_max, reward_at, gamma)
    start = time.perf_counter()
    m = len(refs)
    states, values = s[None], np.zeros(1)
    for level in range(depth):
        n = len(states)
        states = np.repeat(states, m, axis=0)
        index = np.tile(np.arange(m), n)
        states, r, _ = _macro(states, index, g, refs, p, force_limit, x_max, reward_at)
        values = np.repeat(values, m) + gamma**level * r
    best = int(np.argmax(values))
    seq = tuple(int(i) for i in np.unravel_index(best, (m,) * depth))
    return SearchDecision(seq[0], seq, float(values[best]), values.reshape((m,) * depth),
                          time.perf_counter() - start)


def sequence_values_loop(state, sequences, params=None, gains=None, references=None, force_limit=1.0,
                         x_max=X_MAX, reward_at="mean", gamma=1.0) -> np.ndarray:
    """Reference implementation: the value of each sequence, simulated one at a time (no sharing).

    For tests and the benchmark; ``forward_search`` must agree with it.

    Parameters
    ----------
    state : array_like, shape (4,)
    sequences : iterable of sequences of int
        E.g. ``itertools.product(range(12), repeat=4)`` or a subset.

    Returns
    -------
    ndarray, shape (len(sequences),)
    """
    params = CartPoleParams.blog() if params is None else params
    seqs = [tuple(q) for q in sequences]
    depth = len(seqs[0]) if seqs else 1
    s, p, g, refs = _checked(state, params, gains, references, depth, force_limit, x_max, reward_at, gamma)
    out = np.zeros(len(seqs))
    for k, seq in enumerate(seqs):
        cur = s[None]
        for level, i in enumerate(seq):
            cur, r, _ = _macro(cur, np.array([i]), g, refs, p, force_limit, x_max, reward_at)
            out[k] += gamma**level * r[0]
    return out


@dataclass(frozen=True)
class SwingUpResult:
    """A closed-loop run of :func:`swing_up`.

    Attributes
    ----------
    times : ndarray, shape (T + 1,)
        (s), T = n_macros * 50.
    states : ndarray, shape (T + 1, 4)
    forces : ndarray, shape (T,)
        (N), within ±force_limit.
    macro_indices : ndarray of int, shape (n_macros,)
        Chosen controller per macro (0-based).
    decision_times : ndarray, shape (n_macros,)
        Wall time of each search (s).
    """

    times: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    macro_indices: np.ndarray
    decision_times: np.ndarray


def swing_up(state0, n_macros, params=None, gains=None, references=None, depth=4, force_limit=1.0,
             x_max=X_MAX, reward_at="mean", gamma=1.0) -> SwingUpResult:
    """Receding-horizon search: search, run the best first macro for 1 s, repeat ``n_macros`` times.

    Parameters are those of :func:`forward_search`; ``state0`` (4,) is the start
    (the blog's: hanging at rest, ``[0, 0, pi, 0]``) and ``n_macros`` >= 1 the
    number of decisions.

    Returns
    -------
    SwingUpResult
    """
    params = CartPoleParams.blog() if params is None else params
    s, p, g, refs = _checked(state0, params, gains, references, depth, force_limit, x_max, reward_at, gamma)
    integer(n_macros, "n_macros", 1)
    states, forces, chosen, dtimes = [s[None]], [], [], []
    for _ in range(int(n_macros)):
        d = forward_search(s, params, g, refs, depth, force_limit, x_max, reward_at, gamma)
        _, _, roll = _macro(s[None], np.array([d.best_index]), g, refs, p, force_limit, x_max, reward_at)
        states.append(roll.states[1:, 0])
        forces.append(roll.forces[:, 0])
        chosen.append(d.best_index)
        dtimes.append(d.elapsed)
        s = roll.states[-1, 0]
    st = np.concatenate(states)
    return SwingUpResult(np.arange(len(st)) * params.dt, st, np.concatenate(forces),
                         np.array(chosen), np.array(dtimes))


def all_sequences(m=12, depth=4):
    """All ``m**depth`` sequences in the order of ``SearchDecision.values.ravel()``."""
    return itertools.product(range(m), repeat=depth)
