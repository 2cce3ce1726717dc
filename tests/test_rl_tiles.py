"""The tile coder: hand-computed indices and the properties of Sutton and Barto section 9.5.4."""

import numpy as np
import pytest

from cartpole_course.rl import TileCoder
from cartpole_course.rl.tiles import asymmetric_offsets, uniform_offsets


def test_indices_by_hand():
    # width 0.5; asymmetric offsets t * (1, 3) / 4 mod 1: (0, 0), (.25, .75), (.5, .5), (.75, .25)
    coder = TileCoder([0.0, 0.0], [1.0, 1.0], n_tilings=4, tiles_per_dim=2)
    assert coder.n_features == 4 * 3 * 3
    np.testing.assert_array_equal(coder.offsets, [[0, 0], [0.25, 0.75], [0.5, 0.5], [0.75, 0.25]])
    # (0.3, 0.6) is (0.6, 1.2) tile widths: tiles (0,1), (0,1), (1,1), (1,1); index t * 9 + 3 c0 + c1
    assert coder.indices([0.3, 0.6]).tolist() == [1, 9 + 1, 18 + 4, 27 + 4]


def test_mountain_car_docstring_example():
    coder = TileCoder([-1.2, -0.07], [0.6, 0.07], n_tilings=8, tiles_per_dim=8)
    assert coder.n_features == 8 * 81
    assert coder.indices([-0.5, 0.0]).tolist() == [31, 112, 193, 274, 355, 436, 517, 598]


def test_asymmetric_offsets_are_odd_multiples():
    off = asymmetric_offsets(8, 3)
    np.testing.assert_array_equal(off[1], [1 / 8, 3 / 8, 5 / 8])
    np.testing.assert_array_equal(off[3], [3 / 8, (9 % 8) / 8, (15 % 8) / 8])
    for i in range(3):  # in every dimension the tilings' boundaries fall w/n apart
        assert sorted(off[:, i] * 8) == list(range(8))
    assert (uniform_offsets(4, 2) == np.array([[0, 0], [.25, .25], [.5, .5], [.75, .75]])).all()


@pytest.mark.parametrize("d, n, k", [(1, 4, 5), (2, 8, 8), (4, 8, (4, 6, 8, 5))])
def test_exactly_n_tilings_active_features(d, n, k):
    coder = TileCoder(-np.ones(d), np.ones(d), n_tilings=n, tiles_per_dim=k)
    states = np.random.default_rng(0).uniform(-1.5, 1.5, size=(7, 11, d))  # some outside: clipped
    idx = coder.indices(states)
    assert idx.shape == (7, 11, n) and idx.dtype == np.int64
    assert idx.min() >= 0 and idx.max() < coder.n_features
    assert all(len(set(row)) == n for row in idx.reshape(-1, n).tolist())  # one per tiling, all distinct
    feats = coder.features(states)
    assert feats.shape == (7, 11, coder.n_features) and (feats.sum(-1) == n).all()


@pytest.mark.parametrize("offsets", ["asymmetric", "uniform"])
def test_close_states_share_all_but_one_tile(offsets):
    coder = TileCoder([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], n_tilings=8, tiles_per_dim=4, offsets=offsets)
    rng = np.random.default_rng(1)
    s = rng.uniform(0.1, 0.9, size=(5000, 3)) * [1, 2, 3]
    for i in range(3):
        step = np.zeros(3)
        step[i] = coder.width[i] / 8
        delta = rng.uniform(-0.999, 0.999, size=(5000, 1)) * step
        shared = (coder.indices(s) == coder.indices(s + delta)).sum(-1)
        assert shared.min() >= 7


def test_expected_overlap_falls_linearly_with_distance():
    coder = TileCoder([0.0, 0.0], [1.0, 1.0], n_tilings=8, tiles_per_dim=4)
    w = coder.width[0]
    # positions spread evenly over one tile in dimension 0, anywhere in dimension 1
    x = (np.arange(4000) + 0.5) / 4000 * w + w
    s = np.stack([x, np.full_like(x, 0.37)], axis=1)
    for frac in (0.0, 0.125, 0.3, 0.5, 0.75, 1.0, 1.5):
        moved = s + [frac * w, 0.0]
        overlap = (coder.indices(s) == coder.indices(moved)).sum(-1).mean()
        assert overlap == pytest.approx(8 * max(0.0, 1 - frac), abs=0.01), frac


def test_states_outside_the_box_are_clipped():
    coder = TileCoder([-1.0, -2.0], [1.0, 2.0], n_tilings=4, tiles_per_dim=3)
    np.testing.assert_array_equal(coder.indices([5.0, -9.0]), coder.indices([1.0, -2.0]))


def test_hashing_collisions_counted():
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 60), np.linspace(-1, 1, 60)), -1).reshape(-1, 2)
    big = TileCoder([-1, -1], [1, 1], n_tilings=8, tiles_per_dim=8, hash_size=2**40)
    dense = TileCoder([-1, -1], [1, 1], n_tilings=8, tiles_per_dim=8)
    c = big.collisions(grid)
    assert c.tiles == np.unique(dense.indices(grid)).size == 8 * 81
    assert c.collisions == 0
    small = TileCoder([-1, -1], [1, 1], n_tilings=8, tiles_per_dim=8, hash_size=256)
    c = small.collisions(grid)
    assert small.n_features == 256 and c.slots <= 256 and c.collisions == c.tiles - c.slots > 0
    idx = small.indices(grid)
    assert idx.min() >= 0 and idx.max() < 256
    assert dense.collisions(grid).collisions == 0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="low must be < high"):
        TileCoder([0.0, 1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="same size"):
        TileCoder([0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="finite"):
        TileCoder([0.0, -np.inf], [1.0, 1.0])
    coder = TileCoder([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"states must have shape \(\.\.\., 2\).*got shape \(3,\)"):
        coder.indices([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="NaN"):
        coder.indices([np.nan, 0.2])
    with pytest.raises(ValueError, match="n_tilings must be >= 1"):
        TileCoder([0.0], [1.0], n_tilings=0)
    with pytest.raises(TypeError, match="tiles_per_dim must be an integer"):
        TileCoder([0.0], [1.0], tiles_per_dim=2.5)
    with pytest.raises(ValueError, match="tiles_per_dim must be an integer or have shape"):
        TileCoder([0.0, 0.0], [1.0, 1.0], tiles_per_dim=(2, 3, 4))
    with pytest.raises(ValueError, match="offsets must be one of"):
        TileCoder([0.0], [1.0], offsets="random")
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        TileCoder([0.0], [1.0], n_tilings=2, offsets=[[0.0], [1.0]])
    with pytest.raises(ValueError, match="hash_size must be >= 1"):
        TileCoder([0.0], [1.0], hash_size=0)
