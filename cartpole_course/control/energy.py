r"""Energy-shaping swing-up with a switch to LQR near the top.

Åström and Furuta (2000) swing a pendulum up by
controlling its energy rather than its angle; Tedrake's *Underactuated
Robotics* ("Cart-pole: energy shaping") adds a
switch to an LQR balancer near the top. For the Gymnasium cart-pole (pole of
mass :math:`m_p`, pivot-to-centre distance :math:`\ell`, inertia about the pivot
:math:`I_\mathrm{pivot} = \tfrac43 m_p \ell^2`), the pole's equation with the cart acceleration
:math:`\ddot x` as input is :math:`I_\mathrm{pivot}\ddot\theta = m_p g \ell \sin\theta - m_p \ell
\ddot x \cos\theta`, so its energy relative to the upright at rest,

.. math::

    E = \tfrac12 I_\mathrm{pivot} \dot\theta^2 + m_p g \ell (\cos\theta - 1), \qquad
    \dot E = -m_p \ell\, \ddot x\, \dot\theta \cos\theta,

is raised by accelerating the cart against :math:`\dot\theta\cos\theta` when
:math:`E < 0`. See :func:`energy_shaping_policy` for the law; the force that
gives the wanted acceleration is the collocated partial feedback linearisation
of :func:`cartpole_course.pfl.collocated_force`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._validate import as_state, check_params, positive_real
from ..params import CartPoleParams
from .pfl import collocated_force
from ..system.simulate import wrap_angle

__all__ = ["pendulum_energy", "EnergyShapingPolicy", "energy_shaping_policy"]


def pendulum_energy(state, params: CartPoleParams) -> np.ndarray:
    """The pole's mechanical energy (J) relative to upright at rest.

    Parameters
    ----------
    state : array_like, shape (..., 4)
        ``[x (m), x_dot (m/s), theta (rad, 0 = upright), theta_dot (rad/s)]``.
    params : CartPoleParams

    Returns
    -------
    ndarray, shape (...)
        :math:`E = \\tfrac12 J \\dot\\theta^2 + m g \\ell(\\cos\\theta - 1)`: 0 at
        the upright, :math:`-2 m g \\ell` hanging at rest.
    """
    check_params(params)
    s = as_state(state)
    m, ell = params.mass_pole, params.length
    inertia = 4.0 / 3.0 * m * ell**2
    return 0.5 * inertia * s[..., 3] ** 2 + m * params.gravity * ell * (np.cos(s[..., 2]) - 1.0)


#: A gain or limit: a TypeError for a non-number, a ValueError unless finite and > 0 (zero=True: >= 0).
_positive = functools.partial(positive_real, type_error=TypeError)


class EnergyShapingPolicy:
    """Batch policy ``states (..., 4) -> forces (...)``; build it with :func:`energy_shaping_policy`.

    Attributes
    ----------
    params, lqr_gain, force_limit, switch_angle, k_energy, k_position, k_velocity, kick
        As passed to :func:`energy_shaping_policy`.
    """

    def __init__(self, params, k_energy, lqr_gain, force_limit, switch_angle, k_position, k_velocity, kick):
        self.params, self.k_energy, self.lqr_gain = params, k_energy, lqr_gain
        self.force_limit, self.switch_angle = force_limit, switch_angle
        self.k_position, self.k_velocity, self.kick = k_position, k_velocity, kick
        self._cos_switch = math.cos(switch_angle)
        self._mgl = params.mass_pole * params.gravity * params.length

    def desired_acceleration(self, s):
        """Cart acceleration (m/s²) asked for by the energy law, before saturation."""
        p = self.params
        e = pendulum_energy(s, p) / self._mgl
        r = s[..., 3] * np.cos(s[..., 2])
        r = np.where((np.abs(r) < self.kick) & (e < -1.9), -self.kick, r)
        return self.k_energy * p.gravity * e * r - self.k_position * s[..., 0] - self.k_velocity * s[..., 1]

    def in_lqr_region(self, s):
        """True where the balancer acts: :math:`\\cos\\theta > \\cos(\\text{switch\\_angle})`."""
        return np.cos(s[..., 2]) > self._cos_switch

    def __call__(self, state):
        s = np.asarray(state, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != 4:
            raise ValueError(f"state must have shape (..., 4), got shape {s.shape}")
        p = self.params
        # collocated partial feedback linearisation: the force that gives x_ddot = the wanted value
        force = collocated_force(s, self.desired_acceleration(s), p)
        d = s.copy()
        d[..., 2] = wrap_angle(s[..., 2])
        force = np.where(self.in_lqr_region(s), d @ self.lqr_gain, force)
        return np.clip(force, -self.force_limit, self.force_limit)


def energy_shaping_policy(params: CartPoleParams, k_energy=0.5, lqr_gain=None, force_limit=1.0,
                          switch_angle=0.3, k_position=2.0, k_velocity=3.0, kick=0.1) -> EnergyShapingPolicy:
    r"""Energy-shaping swing-up that hands over to an LQR balancer near the top.

    Away from the top, the policy asks for the cart acceleration

    .. math::

        \ddot x_{des} = k_E\, g\, \tilde E\, \dot\theta\cos\theta - k_x x - k_v \dot x,
        \qquad \tilde E = \frac{E}{m g \ell},

    the smooth law of Åström and Furuta with :math:`\dot E = -m\ell k_E g \tilde E
    (\dot\theta\cos\theta)^2`, which drives :math:`\tilde E \to 0` (the upright's
    energy), plus a PD term that keeps the cart near :math:`x = 0` (our addition,
    needed for a ±2.4 m track). The force that produces :math:`\ddot x_{des}`
    in the full model (:math:`\ddot x` is affine in :math:`F`) is clipped to
    ±``force_limit``. Hanging at rest, :math:`\dot\theta\cos\theta = 0` and the law
    would never start: where :math:`\tilde E < -1.9` and
    :math:`|\dot\theta\cos\theta| <` ``kick``, the factor is replaced by
    ``-kick`` (a push that starts the swing).

    Switching rule (stateless, so it works on batches): where
    :math:`\cos\theta > \cos(\text{switch\_angle})`, i.e. the wrapped
    :math:`|\theta| <` ``switch_angle``, the force is the clipped LQR action
    :math:`\mathrm{clip}(K [x, \dot x, \mathrm{wrap}(\theta), \dot\theta])`.
    If the balancer fails to catch the pole it falls out of the region and the
    energy law takes over again.

    Parameters
    ----------
    params : CartPoleParams
        The robot (the blog's is :meth:`CartPoleParams.blog`).
    k_energy : float
        :math:`k_E` (s/rad), > 0.
    lqr_gain : array_like, shape (4,)
        Balancing gain in the reward convention :math:`a = K s` (e.g. from
        :func:`cartpole_course.lqr.finite_horizon_lqr`). Required.
    force_limit : float
        Actuator limit (N).
    switch_angle : float
        Half-width of the LQR region (rad), in (0, π).
    k_position, k_velocity : float
        Cart PD gains :math:`k_x` (1/s²), :math:`k_v` (1/s), >= 0.
    kick : float
        Threshold and size of the start-up push (rad/s), >= 0.

    Returns
    -------
    EnergyShapingPolicy
        Callable on a batch of states (..., 4), usable with :func:`cartpole_course.simulate`.
    """
    check_params(params)
    if lqr_gain is None:
        raise TypeError("lqr_gain is required: a balancing gain of shape (4,) (a = K s)")
    k = np.asarray(lqr_gain, dtype=np.float64).reshape(-1) if np.size(lqr_gain) == 4 else None
    if k is None or not np.all(np.isfinite(k)):
        raise ValueError(f"lqr_gain must be 4 finite numbers, got shape {np.shape(lqr_gain)}")
    k_energy = _positive(k_energy, "k_energy")
    force_limit = _positive(force_limit, "force_limit")
    switch_angle = _positive(switch_angle, "switch_angle")
    if switch_angle >= math.pi:
        raise ValueError(f"switch_angle must be < pi, got {switch_angle!r}")
    return EnergyShapingPolicy(params, k_energy, k, force_limit, switch_angle,
                               _positive(k_position, "k_position", zero=True),
                               _positive(k_velocity, "k_velocity", zero=True), _positive(kick, "kick", zero=True))
