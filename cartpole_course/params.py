"""Physical and simulation parameters of the cart-pole."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

__all__ = ["CartPoleParams", "INTEGRATORS"]

#: Integrators that :func:`cartpole_course.step` knows.
INTEGRATORS = ("euler", "semi-implicit", "rk4")


@dataclass(frozen=True)
class CartPoleParams:
    r"""Parameters of the cart-pole, with Gymnasium's ``CartPole-v1`` as the default.

    Parameters
    ----------
    gravity : float
        Gravitational acceleration g (m/s²), > 0.
    mass_cart : float
        Cart mass m_c (kg), > 0.
    mass_pole : float
        Pole mass m_p (kg), > 0.
    length : float
        Distance ℓ from the pivot to the pole's centre of mass (m), > 0. This is
        Gymnasium's ``length``: half the length of the uniform rod.
    force_mag : float
        Magnitude of the force of Gymnasium's two discrete actions (N), > 0.
    dt : float
        Time step Δt (s), > 0. Gymnasium calls it ``tau``.
    x_threshold : float
        Episode ends when \|x\| exceeds this (m), > 0.
    theta_threshold : float
        Episode ends when \|θ\| exceeds this (rad), > 0. Default 12°.
    integrator : {"euler", "semi-implicit", "rk4"}
        How :func:`cartpole_course.step` advances the state. ``"euler"`` and
        ``"semi-implicit"`` are Gymnasium's two ``kinematics_integrator`` options.

    Raises
    ------
    ValueError
        If a field is not a finite number of the right sign, or the integrator is
        unknown. The message names the field.

    Examples
    --------
    >>> CartPoleParams().length
    0.5
    >>> CartPoleParams.blog().length
    1.0
    """

    gravity: float = 9.8
    mass_cart: float = 1.0
    mass_pole: float = 0.1
    length: float = 0.5
    force_mag: float = 10.0
    dt: float = 0.02
    x_threshold: float = 2.4
    theta_threshold: float = field(default=12 * 2 * math.pi / 360)
    integrator: str = "euler"

    def __post_init__(self):
        for f in fields(self):
            if f.name == "integrator":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(
                    f"CartPoleParams.{f.name} must be a real number, got {value!r} "
                    f"of type {type(value).__name__}"
                )
            if not math.isfinite(value) or value <= 0:
                raise ValueError(
                    f"CartPoleParams.{f.name} must be finite and > 0, got {value!r}"
                )
            object.__setattr__(self, f.name, float(value))
        if self.integrator not in INTEGRATORS:
            raise ValueError(
                f"CartPoleParams.integrator must be one of {INTEGRATORS}, "
                f"got {self.integrator!r}"
            )

    # Derived quantities, named as in Gymnasium's source.
    @property
    def total_mass(self) -> float:
        """m_c + m_p (kg)."""
        return self.mass_pole + self.mass_cart

    @property
    def polemass_length(self) -> float:
        """m_p ℓ (kg m)."""
        return self.mass_pole * self.length

    @classmethod
    def blog(cls, **overrides) -> "CartPoleParams":
        """The blog posts' robot: Gymnasium's cart-pole with ℓ = 1.0 m.

        The blog's linearisation example (seed ``000``) matches Gymnasium's
        equations with ℓ = 1.0 and every other parameter unchanged.
        """
        return cls(**{"length": 1.0, **overrides})

    def replace(self, **changes) -> "CartPoleParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)
