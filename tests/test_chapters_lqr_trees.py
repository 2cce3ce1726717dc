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
