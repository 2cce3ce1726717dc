r"""Tools for reading trained policies on any reward: side-by-side training, traces.

* :func:`train_many` trains several ``(config, seeds)`` jobs side by side in
  joblib processes (a batch of seeds costs about as much wall time as its
  slowest seed, so running configurations side by side is what gains from a
  second core), and :func:`concat_results` joins runs of one configuration
  trained in parts;
* :func:`checkpoints_reached` counts the slide task's checkpoints in recorded
  rewards, :func:`direction_reversals` the sign changes of the cart's velocity,
  :func:`turning_points` its turns after a real sweep, and
  :func:`fit_sine` fits :math:`x(t) \approx c + A \sin(\omega t + \varphi)` to a
  trace (how much of its variance an oscillator explains).
"""

from __future__ import annotations

from dataclasses import replace

import joblib
import numpy as np
import scipy.optimize

from .._validate import integer


__all__ = ["SineFit", "checkpoints_reached", "concat_results", "direction_reversals", "fit_sine", "train_many",
           "turning_points"]


def _train(config, seeds):
    from .batched import train_batched

    return train_batched(replace(config, progress=False), seeds)


def train_many(jobs, n_jobs: int = 1) -> list:
    """Train several ``(config, seeds)`` jobs, side by side in joblib processes.

    Parameters
    ----------
    jobs : sequence of (ReinforceConfig, sequence of int)
        Each job is one :func:`~cartpole_course.rl.train_batched` call. A batch of
        seeds costs about as much wall time as its slowest seed, so give a second
        core a second configuration (or half of the seeds, then
        :func:`concat_results`), and list the longest jobs first.
    n_jobs : int
        Processes (1: all in this process; -1: one per core). The results do not
        depend on it.

    Returns
    -------
    list of BatchedResult
        In the order of ``jobs``.
    """
    jobs = [(config, list(seeds)) for config, seeds in jobs]
    if not jobs:
        raise ValueError("train_many needs at least one (config, seeds) job, got 0")
    n_jobs = integer(n_jobs, "n_jobs", exclude=(0,), what="a non-zero integer (-1: all cores)")
    if n_jobs == 1 or len(jobs) == 1:
        return [_train(c, s) for c, s in jobs]
    workers = min(len(jobs), joblib.cpu_count() if n_jobs < 0 else n_jobs)
    return joblib.Parallel(n_jobs=workers)(joblib.delayed(_train)(c, s) for c, s in jobs)


def concat_results(parts):
    """One :class:`~cartpole_course.rl.BatchedResult` from runs of one configuration on disjoint seeds.

    ``seconds`` is the longest part's (they ran side by side).
    """
    from .batched import BatchedResult

    return BatchedResult.concat(parts)


def checkpoints_reached(rewards, threshold: float = 100.0) -> np.ndarray:
    """Checkpoints reached in each recorded slide episode: steps paid the +500 bonus of Eq. 3.

    Parameters
    ----------
    rewards : array_like, shape (..., T)
        Per-step slide rewards (``EpisodeBatch.rewards``; 0 after the end).
    threshold : float
        Without the bonus a step is paid at most 5; with it at least 400 - 100.

    Returns
    -------
    ndarray of int, shape (...)
    """
    return np.sum(np.asarray(rewards, dtype=np.float64) > threshold, axis=-1)


def direction_reversals(velocities, min_speed: float = 0.0) -> np.ndarray:
    """Changes of the cart's direction along traces of ``x_dot`` (NaN after the end is ignored).

    Parameters
    ----------
    velocities : array_like, shape (..., T)
    min_speed : float
        Only a sign change between two steps with ``|x_dot| > min_speed``
        counts (a bang-bang controller jitters around zero at every step).

    Returns
    -------
    ndarray of int, shape (...)
    """
    v = np.asarray(velocities, dtype=np.float64)
    a, b = v[..., :-1], v[..., 1:]
    flips = (a * b < 0) & (np.abs(a) > min_speed) & (np.abs(b) > min_speed)
    return np.sum(flips, axis=-1)


def turning_points(positions, min_travel: float = 0.5) -> np.ndarray:
    """Sweeps of the cart that end in a turn: reversals of x(t) after a run of at least ``min_travel``.

    A turn is counted when, after the cart has moved ``min_travel`` or more in
    one direction, it comes back by ``min_travel`` from the furthest point it
    reached (a zigzag filter: jitter smaller than ``min_travel`` is ignored).

    Parameters
    ----------
    positions : array_like, shape (..., T)
        Traces of x (m); NaN after the end of an episode.
    min_travel : float
        Hysteresis (m).

    Returns
    -------
    ndarray of int, shape (...)
    """
    x = np.asarray(positions, dtype=np.float64)
    flat = x.reshape(-1, x.shape[-1])
    n = flat.shape[0]
    start = flat[:, 0].copy()
    high, low = start.copy(), start.copy()
    direction = np.zeros(n)  # +1 moving right, -1 moving left, 0 not yet decided
    turns = np.zeros(n, dtype=np.int64)
    for t in range(1, flat.shape[1]):
        xt = flat[:, t]
        ok = np.isfinite(xt)
        high = np.where(ok, np.maximum(high, xt), high)
        low = np.where(ok, np.minimum(low, xt), low)
        up = ok & (direction >= 0) & (high - xt >= min_travel) & ((high - low >= min_travel) | (direction > 0))
        down = ok & (direction <= 0) & (xt - low >= min_travel) & ((high - low >= min_travel) | (direction < 0))
        turns += (up & (direction > 0)) | (down & (direction < 0))
        direction = np.where(up, -1.0, np.where(down, 1.0, direction))
        # after a turn, the extreme of the new sweep starts where the cart is
        high = np.where(down, xt, high)
        low = np.where(up, xt, low)
    return turns.reshape(x.shape[:-1])


class SineFit:
    """Least-squares fit :math:`x(t) \\approx c + A \\sin(\\omega t + \\varphi)` (see :func:`fit_sine`)."""

    def __init__(self, offset, amplitude, omega, phase, r2):
        self.offset, self.amplitude, self.omega, self.phase, self.r2 = offset, amplitude, omega, phase, r2

    @property
    def period(self) -> float:
        """:math:`2\\pi / \\omega`, in the units of ``t``."""
        return 2 * np.pi / self.omega

    def __call__(self, t):
        return self.offset + self.amplitude * np.sin(self.omega * np.asarray(t) + self.phase)

    def __repr__(self):
        return (f"SineFit(offset={self.offset:.3g}, amplitude={self.amplitude:.3g}, period={self.period:.3g}, "
                f"r2={self.r2:.3f})")


def fit_sine(t, x) -> SineFit:
    """Fit one sinusoid to a trace, starting from the strongest frequency of its spectrum.

    Parameters
    ----------
    t, x : array_like, shape (T,)
        Evenly spaced times and the values (NaN entries are dropped).

    Returns
    -------
    SineFit
        With ``r2``, the fraction of the variance of ``x`` the fit explains
        (1: a perfect harmonic oscillation).
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    keep = np.isfinite(x)
    t, x = t[keep], x[keep]
    if x.size < 8:
        raise ValueError(f"fit_sine needs at least 8 finite points, got {x.size}")
    dt = t[1] - t[0]
    spectrum = np.abs(np.fft.rfft(x - x.mean()))
    freqs = np.fft.rfftfreq(x.size, dt)
    k = 1 + int(np.argmax(spectrum[1:]))
    omega0 = 2 * np.pi * freqs[k]
    amp0 = np.sqrt(2) * x.std()

    def model(tt, c, a, w, p):
        return c + a * np.sin(w * tt + p)

    best = None
    for p0 in np.linspace(0, 2 * np.pi, 4, endpoint=False):  # a few phases: the fit is not convex
        try:
            popt, _ = scipy.optimize.curve_fit(model, t, x, p0=[x.mean(), amp0, omega0, p0], maxfev=5000)
        except RuntimeError:
            continue
        sse = float(np.sum((model(t, *popt) - x) ** 2))
        if best is None or sse < best[0]:
            best = (sse, popt)
    if best is None:
        raise RuntimeError("fit_sine: the least-squares fit did not converge")
    sse, (c, a, w, p) = best
    if a < 0:
        a, p = -a, p + np.pi
    if w < 0:
        w, p = -w, np.pi - p
    sst = float(np.sum((x - x.mean()) ** 2))
    return SineFit(float(c), float(a), float(w), float(np.mod(p, 2 * np.pi)), 1.0 - sse / sst if sst > 0 else 0.0)
