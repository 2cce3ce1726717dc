"""cartpole_course.chapters.value_based: the claims and tables of the value-based chapter, on made-up studies."""

from types import SimpleNamespace

import numpy as np

from cartpole_course.chapters import value_based as vb
from cartpole_course.studies.value_based_report004 import FAILURE


def _report004(base=None, theirs=-500.0):
    """A stand-in for the stored sarsa_report004 study: every hypothesis at ``theirs``, the base rows at ``base``."""
    base = base or {"CartPole-v1": 250.0, "MountainCar-v0": -140.0, "Acrobot-v1": -180.0}
    last = {}
    for env_id, level in FAILURE.items():
        last[f"{env_id}/base"] = {"mean": base[env_id], "failure": base[env_id] <= level}
        for name in ("neural", "epsilon", "alpha_decay", "tilings", "cap_terminal"):
            value = min(theirs, level) if env_id != "CartPole-v1" else 10.0
            last[f"{env_id}/{name}"] = {"mean": value, "failure": True}
    return SimpleNamespace(metrics={"last_50": last}, summary={"config": {"episodes": 100}},
                           budget=SimpleNamespace(seeds=2))


def test_report004_claims_disagree_when_our_base_learns():
    claims = vb.report004_claims(_report004())
    assert [c.agrees for c in claims] == [False, False, False]
    assert "episodes 51-100, 2 seeds" in claims[0].note


def test_report004_claims_agree_when_our_base_fails_too():
    failing = {env_id: level for env_id, level in FAILURE.items()}
    assert all(c.agrees for c in vb.report004_claims(_report004(base=failing)))


def test_report004_rows_skip_settings_that_do_not_apply():
    rows = vb.report004_rows(_report004())
    caps = [r["environment"] for r in rows if r["hypothesis"] == "cap_terminal"]
    assert caps == ["MountainCar-v0"]
    assert all(r["failure"] for r in rows)
    assert "failure?" in vb.report004_table(_report004())


def test_solve_rows_count_the_seeds_there():
    metrics = {"MountainCar-v0": {"threshold": -110.0, "episodes_to_threshold": [100, None, 300],
                                  "final_test_mean": [-105.0, -130.0, -108.0]}}
    table = vb.solve_rows(metrics)
    assert "2 of 3" in table and "100, -, 300" in table
    assert f"{np.mean([-105.0, -130.0, -108.0]):.1f}" in table


def test_mountain_car_claims_untested_on_short_runs():
    curve = {"first_50": 300.0, "last_50": 150.0}
    mc = {"n=1 alpha=0.1/8": dict(curve, first_50=500.0), "n=1 alpha=0.2/8": curve,
          "n=1 alpha=0.5/8": curve, "n=8 alpha=0.3/8": dict(curve, first_50=250.0)}
    claims = vb.mountain_car_claims(mc, {"best_n": 4}, mc_episodes=200)
    assert [c.agrees for c in claims] == [True, None, True, True, True]
    assert vb.mountain_car_claims(mc, {"best_n": 4}, mc_episodes=500)[1].agrees is True
    assert vb.mountain_car_claims(mc, {"best_n": 16}, mc_episodes=200)[3].agrees is False
