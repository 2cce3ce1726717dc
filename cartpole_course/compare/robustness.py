r"""Robustness: success against one change of the plant at a time, from the same states.

A :class:`Change` names one parameter of the :class:`~cartpole_course.compare.arena.Plant`
and the levels it takes: a physical parameter (pole mass, pole length, cart
mass) as a factor of its nominal value, or a disturbance (sensor noise, a
constant push) or the actuator limit as a value. :func:`changed_plant` makes
the plant of one level and changes nothing else (``tests/test_compare_robustness.py``
checks every other field). Every contestant was built for the nominal plant
and never sees the change; the rows marked *redesigned* are rebuilt by their
registry entry for the changed plant (their model is updated: the LQR gain is
recomputed for the new masses or length, the MPC's constraint for the new
limit).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .arena import Plant, run

__all__ = ["CHANGES", "Change", "changed_plant", "redesign_applies", "sweep"]

_PHYSICAL = ("mass_pole", "length", "mass_cart")
_FACTORS = (0.5, 0.71, 1.0, 1.41, 2.0)


@dataclass(frozen=True)
class Change:
    """One parameter of the plant and its levels.

    Attributes
    ----------
    name : str
        For tables and plots ("pole mass").
    field : str
        A field of :class:`~cartpole_course.CartPoleParams` (scaled) or of
        :class:`~cartpole_course.compare.arena.Plant` (set).
    levels : tuple of float
        Factors for a physical field, values otherwise.
    unit : str
    """

    name: str
    field: str
    levels: tuple
    unit: str

    @property
    def physical(self) -> bool:
        return self.field in _PHYSICAL

    @property
    def nominal_level(self) -> float:
        return 1.0 if self.physical else {"sensor_noise": 0.0, "push": 0.0}.get(self.field, self.levels[0])


#: The robustness tests of Part IV.
CHANGES = (
    Change("pole mass", "mass_pole", _FACTORS, "x nominal"),
    Change("pole length", "length", _FACTORS, "x nominal"),
    Change("cart mass", "mass_cart", _FACTORS, "x nominal"),
    Change("sensor noise", "sensor_noise", (0.0, 0.005, 0.01, 0.02, 0.05), "std (SI units)"),
    Change("constant push", "push", (0.0, 1.0, 2.0, 4.0, 8.0), "N"),
    Change("actuator limit", "force_limit", (10.0, 7.0, 5.0, 3.0, 2.0), "N"),
)


def changed_plant(plant: Plant, change: Change, level: float) -> Plant:
    """``plant`` with ``change.field`` at ``level`` (a factor of the nominal value for a physical field).

    Raises
    ------
    ValueError
        For a field that is neither a physical parameter nor one of the plant's.
    """
    own = {f.name for f in fields(Plant)} - {"params"}
    if change.physical:
        return plant.replace(**{change.field: getattr(plant.params, change.field) * float(level)})
    if change.field not in own:
        raise ValueError(f"change.field must be one of {_PHYSICAL + tuple(sorted(own))}, got {change.field!r}")
    return plant.replace(**{change.field: float(level)})


def redesign_applies(entry, change: Change) -> bool:
    """Whether a redesigned row makes sense: a model-based entry, and a change its model contains."""
    if not entry.redesign:
        return False
    if change.physical:
        return True
    return change.field == "force_limit" and entry.name == "MPC"


def sweep(contestants, trial, change: Change, plant: Plant | None = None, redesigned=(), results=None) -> dict:
    """Success of each contestant at each level of ``change``, on the same episodes.

    Parameters
    ----------
    contestants : sequence of Contestant
        Built for the nominal ``plant``; they do not see the change.
    trial : Trial
    change : Change
    plant : Plant, optional
        The nominal plant.
    redesigned : sequence of Entry
        Registry entries rebuilt for each changed plant (the rows "NAME, redesigned").
    results : path, optional
        For the entries' ``build``.

    Returns
    -------
    dict
        row name -> bool array (levels, M, E): the success of every member on every episode.
    """
    plant = Plant() if plant is None else plant
    out = {}
    for c in contestants:
        out[c.name] = np.stack([run(c, trial, changed_plant(plant, change, lv)).success for lv in change.levels])
    for entry in redesigned:
        if not redesign_applies(entry, change):
            continue
        rows = []
        for lv in change.levels:
            p = changed_plant(plant, change, lv)
            rows.append(run(entry.build(p, results), trial, p).success)
        out[f"{entry.name}, redesigned"] = np.stack(rows)
    return out
