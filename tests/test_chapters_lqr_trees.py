"""Pictures of the LQR-trees chapter (cartpole_course.chapters.lqr_trees) on a tiny hand-made tree."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cartpole_course import CartPoleParams  # noqa: E402
from cartpole_course.chapters.lqr_trees import branch_paths, funnel_ellipse, plot_basin_maps, plot_tree  # noqa: E402
from cartpole_course.lqr_trees import LQRTree  # noqa: E402


def tiny_tree():
    """The goal and one branch of four nodes that crosses theta = pi."""
    x = np.zeros((5, 4))
    x[1:, 2] = [3.0, 3.1, -3.1, -3.0]
    S = np.tile(np.diag([1.0, 1.0, 4.0, 1.0]), (5, 1, 1))
    return LQRTree(params=CartPoleParams.blog(), force_limit=1.0, Q=np.ones(4), R=1.0, x=x, u=np.zeros(5),
                   K=np.zeros((5, 4)), k=np.zeros(5), S=S, rho=np.full(5, 0.25), next=np.array([0, 2, 3, 4, 0]),
                   ttg=np.array([0, 4, 3, 2, 1]), branch=np.array([-1, 0, 0, 0, 0]), entry=np.ones(5, dtype=bool))


def test_branch_paths_split_where_the_angle_wraps():
    pieces = branch_paths(tiny_tree())
    assert [len(th) for th, _ in pieces] == [2, 2]


def test_funnel_ellipse_lies_on_the_level_set():
    tree = tiny_tree()
    pts = funnel_ellipse(tree, 2, n=40)
    d = pts - tree.x[2, 2:]
    V = np.einsum("ni,ij,nj->n", d, tree.S[2][2:, 2:], d)
    np.testing.assert_allclose(V, tree.rho[2], rtol=1e-12)


def test_plots_draw():
    tree = tiny_tree()
    fig, axes = plt.subplots(1, 3)
    plot_tree(tree, axes[0], n_grid=21, every=1)
    ok = np.zeros((5, 4), dtype=bool)
    ok[2, 1] = True
    plot_basin_maps({"a": ok, "b": ~ok}, np.linspace(-1, 1, 5), np.linspace(-2, 2, 4), axes[1:])
    assert axes[1].get_title() == "a: 5.0 %"
    plt.close(fig)


def test_iteration_stats_and_same_outcome():
    from cartpole_course.chapters.lqr_trees import iteration_stats, same_outcome

    steps = np.array([[10, -1], [20, 30]])
    frac, mean, median = iteration_stats(steps)
    assert frac == 0.75 and mean == 20.0 and median == 20.0
    assert np.isnan(iteration_stats(np.full((2, 2), -1))[1])
    assert same_outcome(steps, np.array([[5, -1], [-1, 7]])) == 0.75


def test_within_relative_is_relative_to_theirs():
    from cartpole_course.chapters.lqr_trees import within_relative

    assert within_relative(94.0, 89.72) and not within_relative(95.0, 89.72)      # 4.8 % and 5.9 % off
    assert within_relative(10.5, 10.0, tol=0.05) and not within_relative(10.6, 10.0, tol=0.05)
    assert not within_relative(float("nan"), 89.72)


def test_report003_claims_judge_each_reading_on_its_own_maps():
    from cartpole_course.chapters.lqr_trees import REPORT003_VARIANT, report003_claims

    lqr = np.full((4, 4), 91)        # origin only: 91 iterations everywhere
    fast = np.full((4, 4), 90)       # the variant, close to the report's 89.72
    slow = np.full((4, 4), 95)       # the variant, 5.9 % above it
    variant = {"deg_lqr_angle": lqr, "deg_near_angle": fast, "rad_lqr_angle": lqr, "rad_near_angle": slow}
    deg, rad = report003_claims(variant, "deg"), report003_claims(variant, "rad")
    assert [c.verdict for c in deg] == ["yes", "yes", "cannot tell", "yes", "yes"]
    assert [c.verdict for c in rad] == ["no", "yes", "cannot tell", "yes", "yes"]
    assert rad[0].theirs == f"{REPORT003_VARIANT['variant']:.2f}" and rad[0].ours == "95.00"
    assert "rad/s" in rad[0].note and "deg/s" in deg[0].note


def test_report003_claims_name_a_bad_reading():
    import pytest

    from cartpole_course.chapters.lqr_trees import report003_claims

    with pytest.raises(ValueError, match="reading must be one of"):
        report003_claims({}, "grad")


def test_failure_rate_bound_is_the_exact_binomial_bound():
    import pytest
    from scipy import stats

    from cartpole_course.chapters.lqr_trees import failure_rate_bound

    # no failure: 1 - 0.05^(1/n), close to the rule of three's 3/n
    assert failure_rate_bound(0, 1000) == pytest.approx(1 - 0.05 ** (1 / 1000), rel=1e-10)
    assert failure_rate_bound(0, 1000) == pytest.approx(3 / 1000, rel=0.01)
    # at the bound, k or fewer failures have probability 5 %
    p = failure_rate_bound(7, 3000)
    assert stats.binom.cdf(7, 3000, p) == pytest.approx(0.05, rel=1e-8)
    assert failure_rate_bound(5, 5) == 1.0
    for bad, match in (((1, 0), "n must be"), ((4, 3), "failures must be"), ((0, 10, 1.0), "confidence must")):
        with pytest.raises(ValueError, match=match):
            failure_rate_bound(*bad)


def test_report003_b_formula_as_printed():
    from cartpole_course.chapters.lqr_trees import report003_b_formula

    b = report003_b_formula(CartPoleParams())          # M = 1, m = 0.1, l = 2 * 0.5
    np.testing.assert_allclose(b.ravel(), [0.0, 1 / 1.1, 0.0, -2 / (1.1 * (4 / 3 + 1.1))], rtol=1e-12)
