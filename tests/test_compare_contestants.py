"""The registry: rows build themselves from the package and results/, or say why they cannot."""

import json

import numpy as np
import pytest
import torch

from cartpole_course import CartPoleParams, lqr, search
from cartpole_course.compare import (ENTRIES, ForcePolicy, Plant, SearchPolicy, build_contestants, get_entry,
                                     lqr_design, run, swingup_trial)
from cartpole_course.rl import PolicyNetwork, save_policies


def test_lqr_design_is_dlqr_for_report_002_weights():
    p = CartPoleParams()
    Ts, Ta = lqr.upright_discrete_system(p)
    np.testing.assert_array_equal(lqr_design(p), lqr.dlqr_gain(Ts, Ta, 5 * np.eye(4), 1.0)[0])


def test_missing_chapters_give_rows_with_reasons(tmp_path):
    built, missing = build_contestants(results=tmp_path)
    names = [c.name for c in built]
    assert names[:5] == ["LQR", "clamped LQR", "MPC", "energy shaping", "search"] and "random" in names
    reasons = {m.name: m.reason for m in missing}
    assert "no stored results in" in reasons["REINFORCE"] and "variance" in reasons["REINFORCE"]
    assert reasons["LQR-tree"].startswith("not landed yet")
    assert {c.name for c in built} | set(reasons) == {e.name for e in ENTRIES}


def _fake_variance(root, obs_dim=4, seeds=2):
    out = root / "variance"
    out.mkdir(parents=True)
    nets = [PolicyNetwork(obs_dim, 2, generator=torch.Generator().manual_seed(s)) for s in range(seeds)]
    save_policies(None, out / "policies.npz", limit_200=nets, limit_500=nets)
    np.savez_compressed(out / "variance.npz", episode_lengths_500=np.full((seeds, 3), 20, dtype=np.int16))
    summary = {"study": "variance", "seeds": list(range(seeds)), "wall_seconds": 12.0,
               "budget": {"seeds": seeds, "episodes": 3}, "config": {"limits": [200, 500]}}
    (out / "summary.json").write_text(json.dumps(summary))


def test_stored_reinforce_policies_become_a_contestant(tmp_path):
    _fake_variance(tmp_path)
    built, _ = build_contestants(names=["REINFORCE", "REINFORCE, greedy"], results=tmp_path)
    assert [c.members for c in built] == [2, 2]
    assert built[0].stochastic and not built[1].stochastic
    assert built[0].needs.env_steps == 60 and built[0].needs.train_seconds == 3.0


def test_stored_policies_of_the_wrong_size_are_not_connected(tmp_path):
    _fake_variance(tmp_path, obs_dim=6)
    built, missing = build_contestants(names=["REINFORCE"], results=tmp_path)
    assert not built
    assert "not connected" in missing[0].reason and "obs_dim = 6, but 4 was asked for" in missing[0].reason


def test_get_entry_names_the_known_rows():
    with pytest.raises(ValueError, match="unknown contestant 'PID'"):
        get_entry("PID")


def test_model_based_rows_redesign_for_the_plant():
    long_pole = Plant(CartPoleParams(length=1.0))
    c = get_entry("clamped LQR").build(long_pole, None)
    np.testing.assert_array_equal(c.extra["K"], lqr_design(long_pole.params))


def test_search_policy_is_the_chapters_receding_horizon_search():
    p = CartPoleParams()
    gains = search.reference_gains(p)
    s0 = np.array([0.0, 0.0, np.pi - 0.3, 0.0])
    ref = search.swing_up(s0, 2, p, gains, depth=1, force_limit=10.0, x_max=p.x_threshold)
    trial = swingup_trial(1, steps=100)
    trial = trial.__class__("one", s0[None], 100, trial.x_limit, trial.theta_limit, "hold", 0, np.arange(1), trial.tol)
    ours = run(ForcePolicy(SearchPolicy(p, gains, depth=1, force_limit=10.0, x_max=p.x_threshold), stateful=True),
               trial, record=True)
    np.testing.assert_array_equal(ours.states[:, 0, 0], ref.states)


def test_the_stored_lqr_tree_plays_as_its_own_policy():
    from cartpole_course.compare import balance_trial
    from cartpole_course.physics import step_unchecked

    built, missing = build_contestants(names=["LQR-tree"])
    assert not missing and built[0].extra["tree"].params == CartPoleParams()  # Part IV's tree, for this plant
    assert "lqr_tree_arena" in built[0].note and "another robot" not in built[0].note
    trial = balance_trial(2, steps=20)
    ep = run(built[0], trial, record=True)
    policy, s = built[0].extra["tree"].policy, trial.starts.copy()
    for t in range(20):
        f = np.clip(policy(s), -10.0, 10.0)
        np.testing.assert_array_equal(ep.forces[t, 0], f)
        s = step_unchecked(s, f, CartPoleParams())


def test_report004_agents_come_from_pg_cartpole():
    built, missing = build_contestants(names=["REINFORCE with baseline", "one-step actor-critic"])
    assert not missing and [c.members for c in built] == [10, 10]
    assert built[0].source == "rl/reinforce_baseline.py" and built[1].source == "rl/one_step_ac.py"
    assert all(c.needs.env_steps > 0 and not c.needs.model for c in built)


def test_without_part_iv_tree_the_lqr_trees_chapter_tree_plays_and_says_so(tmp_path):
    import shutil

    from cartpole_course.studies import RESULTS

    (tmp_path / "lqr_trees").mkdir()
    shutil.copy(RESULTS / "lqr_trees" / "tree.npz", tmp_path / "lqr_trees" / "tree.npz")
    built, missing = build_contestants(names=["LQR-tree"], results=tmp_path)
    assert not missing and built[0].extra["tree"].params.length == 1.0  # built for the blog's robot
    assert "another robot" in built[0].note and "(lqr_trees)" in built[0].note


def test_sarsa_plays_the_stored_final_weights_of_its_study():
    from cartpole_course.compare.contestants import SARSA_STUDY
    from cartpole_course.studies import load_results
    from cartpole_course.rl import TEST_SEED, evaluate_policies

    built, missing = build_contestants(names=["n-step SARSA"])
    assert not missing and built[0].members == 10 and SARSA_STUDY in built[0].note
    stored = load_results(SARSA_STUDY)
    assert built[0].needs.env_steps == stored.arrays("cartpole")["returns"].sum(axis=1).mean()
    # its members are the stored policies: the one evaluator gives the study's last greedy test of seed 0
    member = built[0].policy.policies[0]
    returns = evaluate_policies([member], 3, TEST_SEED, greedy=True).returns[0]
    np.testing.assert_array_equal(returns, stored.arrays("cartpole")["tests"][0, -1, :3])


def test_a_diverged_seed_is_left_out_and_named(tmp_path):
    import json
    import shutil

    import torch

    from cartpole_course.studies import RESULTS, load_results

    stored = load_results("ac_blog")
    key = stored.summary["config"]["configs"]["vanilla"]["key"]
    with np.load(stored.file("networks.npz"), allow_pickle=False) as data:   # numpy alone (cartpole_course.rl.io)
        group = json.loads(data["header"].item())["groups"][f"{key}_policy"]
        saved = [{"state_dict": {p: torch.from_numpy(data[f"{key}_policy/{i}/{p}"]) for p in e["params"]}}
                 for i, e in enumerate(group)]
    finite = [all(bool(torch.isfinite(t).all()) for t in e["state_dict"].values()) for e in saved]
    diverged = [s for s, ok in zip(stored.summary["seeds"], finite) if not ok]
    assert diverged, "the stored vanilla run has no diverged seed any more: this test needs another case"
    built, missing = build_contestants(names=["actor-critic (blog, vanilla)"])
    assert not missing and built[0].members == sum(finite)
    assert f"seeds {', '.join(map(str, diverged))} diverged in training" in built[0].note
    # the members are the finite seeds, in order
    kept = [e for e, ok in zip(saved, finite) if ok]
    for member, entry in zip(built[0].policy.policies, kept):
        for name, t in member.state_dict().items():
            assert torch.equal(t, entry["state_dict"][name])

    # a run of which every seed diverged has no row, and says why
    shutil.copytree(RESULTS / "ac_blog", tmp_path / "ac_blog")
    path = tmp_path / "ac_blog" / "networks.npz"
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update({k: np.full_like(a, np.nan) for k, a in arrays.items() if k.startswith(f"{key}_policy/")})
    np.savez(path, **arrays)
    _, missing = build_contestants(names=["actor-critic (blog, vanilla)"], results=tmp_path)
    assert "non-finite weights" in missing[0].reason and "every seed" in missing[0].reason


def test_rows_without_playable_weights_say_why(tmp_path):
    import shutil

    from cartpole_course.compare.contestants import SARSA_STUDY
    from cartpole_course.studies import RESULTS

    # a SARSA study stored before the studies kept their weights
    shutil.copytree(RESULTS / SARSA_STUDY, tmp_path / SARSA_STUDY)
    (tmp_path / SARSA_STUDY / "cartpole_policies.npz").unlink()
    _, missing = build_contestants(names=["n-step SARSA"], results=tmp_path)
    assert "stores no weights" in missing[0].reason
