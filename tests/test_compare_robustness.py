"""The robustness harness changes only the parameter it names."""

from dataclasses import fields

import numpy as np
import pytest

from cartpole_course import CartPoleParams
from cartpole_course.compare import (CHANGES, Change, Plant, balance_trial, build_contestants, changed_plant, get_entry,
                                     redesign_applies, sweep)


def _differences(a: Plant, b: Plant) -> set:
    out = {f.name for f in fields(Plant) if f.name != "params" and getattr(a, f.name) != getattr(b, f.name)}
    return out | {f.name for f in fields(CartPoleParams) if getattr(a.params, f.name) != getattr(b.params, f.name)}


@pytest.mark.parametrize("change", CHANGES, ids=[c.name for c in CHANGES])
def test_each_change_touches_only_its_field(change):
    nominal = Plant()
    for level in change.levels:
        plant = changed_plant(nominal, change, level)
        diff = _differences(nominal, plant)
        assert diff <= {change.field}, diff
        if level != change.nominal_level:
            assert diff == {change.field}
    assert changed_plant(nominal, change, change.nominal_level) == nominal


def test_physical_levels_are_factors():
    plant = changed_plant(Plant(), CHANGES[1], 2.0)
    assert plant.params.length == 1.0 and plant.params.mass_pole == 0.1


def test_unknown_field_is_refused():
    with pytest.raises(ValueError, match="change.field must be one of"):
        changed_plant(Plant(), Change("wind", "wind", (0.0,), "N"), 1.0)


def test_redesign_applies_to_model_changes_only():
    mpc, lqr, rein = get_entry("MPC"), get_entry("clamped LQR"), get_entry("REINFORCE")
    pole, noise, limit = CHANGES[0], CHANGES[3], CHANGES[5]
    assert redesign_applies(lqr, pole) and redesign_applies(mpc, limit)
    assert not redesign_applies(lqr, noise) and not redesign_applies(lqr, limit) and not redesign_applies(rein, pole)


def test_sweep_returns_success_per_level_member_and_episode():
    contestants, _ = build_contestants(names=["clamped LQR", "random"])
    trial = balance_trial(4, steps=60)
    res = sweep(contestants, trial, CHANGES[1], redesigned=[get_entry("clamped LQR")])
    assert set(res) == {"clamped LQR", "random", "clamped LQR, redesigned"}
    assert res["clamped LQR"].shape == (5, 1, 4) and res["clamped LQR"].dtype == bool
    np.testing.assert_array_equal(res["clamped LQR"][2], res["clamped LQR, redesigned"][2])  # nominal level
