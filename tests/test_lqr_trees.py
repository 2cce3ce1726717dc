"""LQR-trees: TVLQR, funnels by falsification, the tree's policy, files, determinism and input checks."""

import math

import numpy as np
import pytest

from cartpole_course import CartPoleParams, lqr, simulate, wrap_angle
from cartpole_course.basins import DEFAULT_TOL, basin_of_attraction
from cartpole_course.lqr_trees import FORMAT_VERSION, LQRTree, TreeFileError, build_tree, quadratic_forms
from cartpole_course.lqr_trees_build import (TreeRun, _exclude_starts, add_branch, check_region, falsify,
                                             goal_funnel, run_tree, sample_in_ellipsoid)
from cartpole_course.lqr_trees_tvlqr import affine_systems, goal_lqr, tvlqr

PARAMS = CartPoleParams.blog()
Q, R = (1.0, 1.0, 10.0, 1.0), 10.0
REGION = [[-0.05, -0.05, -math.pi, -8.0], [0.05, 0.05, math.pi, 8.0]]
SMALL = dict(max_rounds=2, batch_size=16, horizon=600, goal_samples=150, branches_per_round=2)


@pytest.fixture(scope="module")
def small_tree():
    return build_tree(PARAMS, 1.0, REGION, 3, **SMALL)


# ------------------------------------------------------------------ TVLQR
def test_tvlqr_along_an_equilibrium_is_the_time_invariant_lqr():
    K, S = goal_lqr(PARAMS, Q, R)
    Ts, Ta = lqr.upright_discrete_system(PARAMS)
    np.testing.assert_allclose(K, lqr.dlqr_gain(Ts, Ta, np.diag(Q), np.array([[R]]))[0], rtol=1e-12)
    ctl = tvlqr(PARAMS, np.zeros((201, 4)), np.zeros(200), Q, R, S)
    np.testing.assert_allclose(ctl.K, np.broadcast_to(K, (200, 4)), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ctl.S, np.broadcast_to(S, (201, 4, 4)), rtol=1e-8)
    assert np.all(ctl.k == 0.0)


def test_tvlqr_offset_steers_to_the_parent_node():
    _, S = goal_lqr(PARAMS, Q, R)
    # a trajectory resting 0.1 m right of the goal (an equilibrium): the constant term acts like the
    # goal's LQR on the offset (not exactly: the running cost penalises the deviation from the trajectory)
    xs = np.tile([0.1, 0.0, 0.0, 0.0], (51, 1))
    ctl = tvlqr(PARAMS, xs, np.zeros(50), Q, R, S, offset=xs[-1])
    K_goal, _ = goal_lqr(PARAMS, Q, R)
    np.testing.assert_allclose(ctl.k[0], K_goal @ xs[0], rtol=0.02)
    np.testing.assert_allclose(ctl.K, np.broadcast_to(K_goal, (50, 4)), rtol=1e-9, atol=1e-9)
    assert np.all(tvlqr(PARAMS, xs, np.zeros(50), Q, R, S).k == 0.0)


def test_affine_column_is_zero_on_a_simulated_trajectory_and_not_otherwise():
    roll = simulate(lambda s: 0.3 * np.ones(s.shape[:-1]), np.array([0.0, 0.0, 0.4, 0.0]), 30, PARAMS)
    Ts, Ta = affine_systems(PARAMS, roll.states, roll.forces)
    assert np.abs(Ts[:, :4, 4]).max() < 1e-12
    Ts2, _ = affine_systems(PARAMS, roll.states, roll.forces + 0.1)
    np.testing.assert_allclose(Ts2[:, 1, 4], 0.1 * Ta[:, 1, 0], rtol=1e-9)  # x_ddot is affine in F


# --------------------------------------------------------------- funnels
def test_goal_funnel_contains_only_converging_states_on_a_fresh_sample():
    K, S = goal_lqr(PARAMS, Q, R)
    rho, sims = goal_funnel(PARAMS, K, S, 1.0, np.random.default_rng(0), n_samples=300)
    assert sims >= 300 and 0 < rho < 1e4
    fresh = sample_in_ellipsoid(S, rho, 400, np.random.default_rng(123))
    roll = simulate(lambda s: np.asarray(s) @ K, fresh, 500, PARAMS, force_limit=1.0)
    tail = roll.states[-51:].copy()
    tail[..., 2] = wrap_angle(tail[..., 2])
    assert not roll.left_track.any()
    assert np.all(np.abs(tail) <= np.asarray(DEFAULT_TOL))


def test_sample_in_ellipsoid_stays_inside():
    _, S = goal_lqr(PARAMS, Q, R)
    z = sample_in_ellipsoid(S, 2.0, 1000, np.random.default_rng(1))
    V = np.einsum("ni,ij,nj->n", z, S, z)
    assert V.max() <= 2.0 + 1e-9 and V.max() > 1.8


def test_falsify_shrinks_exactly_to_below_the_failed_path():
    tree = _goal_only_tree(rho=50.0)
    tree.rho = np.array([50.0, 40.0, 30.0])
    run = TreeRun(3, 2)
    run.success[:] = [False, True, False]
    run.left[:] = [True, False, True]
    run.entry_step[:] = 0
    run.visit_node[:, 0], run.visit_value[:, 0] = [1, 2, -1], [10.0, 35.0, np.inf]   # failed: shrinks 1 and 2
    run.visit_node[:, 1], run.visit_value[:, 1] = [1, 1, 1], [1.0, 1.0, 1.0]         # succeeded: no change
    run.visit_node[:, 2], run.visit_value[:, 2] = [0, 1, -1], [60.0, 20.0, np.inf]   # failed: 0 stays (60 > 50)
    assert falsify(tree, run, margin=0.99) == 1
    np.testing.assert_allclose(tree.rho, [50.0, 9.9, 30.0])
    run.left[0] = False                      # out of time instead: only the entry (step 0) counts
    tree.rho = np.array([50.0, 40.0, 30.0])
    falsify(tree, run, margin=0.99)
    np.testing.assert_allclose(tree.rho, [50.0, 9.9, 30.0])
    run.visit_value[:, 0] = [100.0, 20.0, np.inf]
    tree.rho = np.array([50.0, 40.0, 30.0])
    falsify(tree, run, margin=0.99)          # the later visit (step 1, value 20) does not count
    np.testing.assert_allclose(tree.rho, [50.0, 19.8, 30.0])


def test_run_tree_reports_track_exit_as_failure():
    tree = _goal_only_tree(rho=1.0)                 # the start is outside: assigned to the goal's LQR
    run = run_tree(tree, np.array([[2.3, 2.0, 0.0, 0.0]]), 200)
    assert not run.success[0] and run.end_step[0] < 200


def _goal_only_tree(rho):
    K, S = goal_lqr(PARAMS, Q, R)
    return LQRTree(params=PARAMS, force_limit=1.0, Q=np.array(Q), R=R, x=np.zeros((1, 4)), u=np.zeros(1),
                   K=K[None], k=np.zeros(1), S=S[None], rho=np.array([rho]), next=np.zeros(1, dtype=int),
                   ttg=np.zeros(1, dtype=int), branch=np.full(1, -1), entry=np.ones(1, dtype=bool))


def test_quadratic_forms_wrap_the_angle():
    _, S = goal_lqr(PARAMS, Q, R)
    a = quadratic_forms(np.array([[0, 0, 0.1, 0.0], [0, 0, 0.1 + 2 * math.pi, 0.0]]), np.zeros((1, 4)), S[None])
    assert a[0, 0] == pytest.approx(a[1, 0]) and a[0, 0] == pytest.approx(S[2, 2] * 0.01)


# ------------------------------------------------------------------ the tree
def test_tree_structure(small_tree):
    t = small_tree
    assert t.n_branches >= 2 and t.next[0] == 0 and t.ttg[0] == 0
    # every successor chain ends at the goal, and time-to-go drops by one per step along a branch
    inner = (t.next != 0) & (np.arange(t.n_nodes) > 0)
    assert np.all(t.ttg[inner] == t.ttg[t.next[inner]] + 1)
    assert np.all(np.abs(t.u) <= t.force_limit + 1e-12)
    assert t.info["seed"] == 3 and t.info["tree_simulations"] == t.info["rounds"] * SMALL["batch_size"]


def test_tree_covers_at_least_the_goal_lqr_region(small_tree):
    th, om = np.linspace(-0.6, 0.6, 13), np.linspace(-2.0, 2.0, 13)
    T, O = np.meshgrid(th, om, indexing="ij")
    grid = np.stack([0 * T, 0 * T, T, O], axis=-1)
    d = grid.copy()
    in_goal = np.einsum("...i,ij,...j->...", d, small_tree.S[0], d) <= small_tree.rho[0]
    assert in_goal.sum() >= 5
    tree_basin = basin_of_attraction(small_tree.policy, th, om, PARAMS, steps=500, force_limit=1.0)
    assert np.all(small_tree.contains(grid)[in_goal])
    assert np.all(tree_basin.success[in_goal])
    assert tree_basin.success.sum() >= in_goal.sum()


def test_policy_is_batched_and_usable_with_simulate(small_tree):
    s0 = np.array([[0.0, 0.0, math.pi, 0.0], [0.0, 0.0, 0.1, 0.0]])
    roll = simulate(small_tree.policy, s0, 20, PARAMS, force_limit=1.0)
    one = simulate(small_tree.policy, s0[1], 20, PARAMS, force_limit=1.0)
    np.testing.assert_array_equal(roll.forces[:, 1], one.forces)
    assert np.all(np.abs(roll.forces) <= 1.0)
    assert np.shape(small_tree.policy(np.zeros((3, 2, 4)))) == (3, 2)


def test_policy_follows_successors_and_restarts_for_a_new_rollout(small_tree):
    pol = small_tree.policy
    s = np.array([[0.0, 0.0, 0.2, 0.0]])
    pol(s)
    first = pol.node.copy()
    f = pol._force
    pol(simulate(lambda _: f, s, 1, PARAMS).states[-1])
    assert pol.node[0] == small_tree.next[first[0]] and pol.n_assigned == 1
    pol(np.array([[0.0, 0.0, -2.0, 1.0]]))      # not where the last force led: assigned afresh
    assert pol.n_assigned == 2


def test_policy_hands_states_in_the_goal_funnel_to_the_goal(small_tree):
    from cartpole_course.studies import RESULTS

    # the arena's tree: near upright, select() prefers a branch node for about half of Gymnasium's starts
    tree = LQRTree.load(RESULTS / "lqr_tree_arena" / "tree.npz")
    starts = np.random.default_rng(0).uniform(-0.05, 0.05, (300, 4))
    in_goal = tree.in_goal_funnel(starts)
    chosen = tree.select(starts)[0]
    assert in_goal.mean() > 0.9 and (chosen[in_goal] != 0).any()
    V0 = quadratic_forms(starts, tree.x[:1], tree.S[:1])[:, 0]
    np.testing.assert_array_equal(in_goal, V0 <= tree.rho[0])
    pol = tree.policy
    forces = pol(starts)
    np.testing.assert_array_equal(pol.node, np.where(in_goal, 0, chosen))
    np.testing.assert_array_equal(forces[in_goal], tree.force(starts[in_goal], np.zeros(in_goal.sum(), int)))
    # and the goal's LQR keeps those starts within Gymnasium's 12 degrees for 500 steps, on the tree's robot
    roll = simulate(tree.policy, starts[in_goal], 500, tree.params, force_limit=tree.force_limit)
    assert np.abs(roll.states[..., 2]).max() < 0.2094 and not roll.left_track.any()


def test_save_load_round_trip(small_tree, tmp_path):
    path = small_tree.save(tmp_path / "tree.npz")
    back = LQRTree.load(path)
    assert back.params == small_tree.params and back.force_limit == small_tree.force_limit
    for name in ("x", "u", "K", "k", "S", "rho", "next", "ttg", "branch", "entry"):
        np.testing.assert_array_equal(getattr(back, name), getattr(small_tree, name))
    assert back.info["seed"] == small_tree.info["seed"]
    states = np.random.default_rng(0).uniform(REGION[0], REGION[1], size=(50, 4))
    np.testing.assert_array_equal(back.policy(states), small_tree.policy(states))
    with np.load(path, allow_pickle=False) as data:   # portable: no pickled objects
        assert set(data.files) >= {"header", "x", "S", "rho"}


def test_load_rejects_another_version_and_other_files(small_tree, tmp_path):
    path = small_tree.save(tmp_path / "tree.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    header = arrays["header"].item().replace(f'"version": {FORMAT_VERSION}', '"version": 999')
    arrays["header"] = np.array(header)
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.raises(TreeFileError, match="version 999"):
        LQRTree.load(tmp_path / "old.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(TreeFileError, match="not an LQR-tree file"):
        LQRTree.load(tmp_path / "other.npz")


def test_build_is_deterministic_under_a_seed(small_tree):
    again = build_tree(PARAMS, 1.0, REGION, 3, **SMALL)
    for name in ("x", "u", "K", "S", "rho", "next"):
        np.testing.assert_array_equal(getattr(again, name), getattr(small_tree, name))


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("region, match", [
    ([[0, 0, 1.0, 0], [1, 1, 1.0, 1]], r"low >= high for \['theta'\]"),
    ([[0, 0, 2.0, 0], [1, 1, 1.0, 1]], "low must be < high"),
    ([[0, 0], [1, 1]], "two 4-vectors"),
])
def test_bad_region(region, match):
    with pytest.raises(ValueError, match=match):
        check_region(region)
    with pytest.raises(ValueError, match=match):
        build_tree(PARAMS, 1.0, region, 0)


@pytest.mark.parametrize("limit", [0.0, -1.0, math.inf])
def test_bad_force_limit(limit):
    with pytest.raises(ValueError, match="force_limit must be finite and > 0"):
        build_tree(PARAMS, limit, REGION, 0)


def test_bad_seed_and_params():
    with pytest.raises(TypeError, match="seed must be an int"):
        build_tree(PARAMS, 1.0, REGION, 0.5)
    with pytest.raises(TypeError, match="params must be a CartPoleParams"):
        build_tree("blog", 1.0, REGION, 0)


def test_final_passes_falsify_inside_the_funnels_and_stop_at_the_first_clean_one(small_tree):
    t = build_tree(PARAMS, 1.0, REGION, 3, **SMALL, final_batch=40, final_rounds=3, final_margin=0.5)
    passes = t.info["final_passes"]
    assert 1 <= len(passes) <= 3 and t.info["final_simulations"] == 40 * len(passes)
    assert all(p["samples"] == 40 for p in passes)
    assert all(p["failures"] > 0 for p in passes[:-1])           # it went on only after a failure
    assert passes[-1]["failures"] == 0 or len(passes) == 3
    before = small_tree                                           # the rounds are the same: the passes come after
    np.testing.assert_array_equal(t.x, before.x)
    assert np.all(t.rho <= before.rho) and (np.any(t.rho < before.rho) or passes[0]["failures"] == 0)


def test_excluding_a_failing_start_removes_it_from_every_funnel(small_tree, tmp_path):
    tree = LQRTree.load(small_tree.save(tmp_path / "tree.npz"))     # a copy to shrink
    starts = np.array([[0.0, 0.0, 0.05, 0.0], [0.0, 0.0, -2.5, 3.0]])
    assert tree.contains(starts).any()
    changed = _exclude_starts(tree, starts, 0.5)
    assert changed >= 1 and not tree.contains(starts).any()
    assert _exclude_starts(tree, starts[:0], 0.5) == 0


def test_bad_final_margin():
    with pytest.raises(ValueError, match="final_margin"):
        build_tree(PARAMS, 1.0, REGION, 0, final_margin=1.0)


def test_a_trajectory_that_leaves_the_track_is_refused():
    tree = _goal_only_tree(rho=100.0)
    xs = np.zeros((11, 4))
    xs[:, 0] = np.linspace(0.0, 3.0, 11)
    with pytest.raises(ValueError, match="leaves the track"):
        add_branch(tree, xs, np.zeros(10), 0, 100.0, 5)
    with pytest.raises(ValueError, match="states must have shape"):
        add_branch(tree, xs, np.zeros(4), 0, 100.0, 5)
