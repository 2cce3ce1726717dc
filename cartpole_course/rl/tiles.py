r"""Tile coding: a continuous state as a handful of active binary features.

A *tiling* cuts a box :math:`[\text{low}, \text{high}]` of the state space into
a grid of tiles; a state activates the one tile of the grid it falls in. A
:class:`TileCoder` lays ``n_tilings`` such grids over the box, each shifted by
a fraction of a tile, so a state activates exactly ``n_tilings`` tiles, one per
tiling, and two nearby states share most of them (Sutton and Barto 2018,
section 9.5.4). With a tile width :math:`w_i` in dimension :math:`i`, tiling
:math:`t` puts state :math:`s` in the tile of integer coordinates

.. math::

    c_{t,i} = \Big\lfloor \frac{s_i - \text{low}_i}{w_i} + o_{t,i} \Big\rfloor ,
    \qquad w_i = \frac{\text{high}_i - \text{low}_i}{k_i},

where :math:`k_i` is the number of tiles per dimension and :math:`o_{t,i} \in
[0, 1)` the offset of tiling :math:`t`, in tile widths. Sutton and Barto's
*asymmetric* offsets displace tiling :math:`t` by :math:`t` times the vector
:math:`(1, 3, 5, \dots)` in units of :math:`w / n`, modulo one tile:
:math:`o_{t,i} = ((2i + 1)\, t \bmod n) / n` with :math:`n` = ``n_tilings``.
The odd numbers are prime to a power of two, so in each dimension the tilings'
boundaries fall :math:`w_i / n` apart, and the tilings do not line up along the
diagonal as *uniform* offsets (:math:`o_{t,i} = t / n`) do.

Each tiling has :math:`k_i + 1` tiles per dimension (the shifted grid must still
cover the box), so the dense feature index of tiling :math:`t` is

.. math::

    \text{index} = t \prod_i (k_i + 1) + \operatorname{ravel}(c_{t,1}, \dots, c_{t,d}),

with the last coordinate varying fastest (``numpy.ravel_multi_index``).

**Clipping.** States outside the box are clipped to it first: a velocity above
``high`` gets the features of ``high``. CartPole's and Acrobot's velocities are
unbounded or bounded far beyond where the agent goes, so the ranges are a
choice (see :mod:`cartpole_course.rl.sarsa`), and the tiles at the box's edge
stand for everything beyond it.

**Hashing.** With ``hash_size``, each dense index is mixed by a fixed 64-bit
hash (the SplitMix64 finaliser) and taken modulo ``hash_size``, as Sutton's
``tiles3`` does once its index hash table is full. Unlike ``tiles3``'s table,
which hands out indices in the order tiles are first visited, ours is a pure
function of the state, so every run, batched or not, sees the same indices;
two tiles that land in one slot share a weight. :meth:`TileCoder.collisions`
counts them for a set of states.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import integer

__all__ = ["Collisions", "TileCoder", "asymmetric_offsets", "uniform_offsets"]

OFFSETS = ("asymmetric", "uniform")


def asymmetric_offsets(n_tilings: int, d: int) -> np.ndarray:
    """Sutton and Barto's offsets: tiling t shifted by t (1, 3, 5, ...) / n_tilings, modulo 1 tile.

    Returns
    -------
    ndarray, shape (n_tilings, d)
        Offsets in tile widths, each in [0, 1).
    """
    t = np.arange(n_tilings)[:, None]
    odd = 2 * np.arange(d)[None, :] + 1
    return ((t * odd) % n_tilings) / n_tilings


def uniform_offsets(n_tilings: int, d: int) -> np.ndarray:
    """Every dimension shifted alike: tiling t by t / n_tilings of a tile (the diagonal artefact of S&B Fig. 9.11)."""
    return np.repeat((np.arange(n_tilings) / n_tilings)[:, None], d, axis=1)


def _splitmix64(keys: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser on uint64 (wrapping arithmetic): a fixed, well-mixed hash."""
    z = keys.astype(np.uint64) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@dataclass(frozen=True)
class Collisions:
    """How a hashed table treated a set of states: distinct tiles, slots they use, and tiles that share a slot."""

    tiles: int
    """Distinct (tiling, tile) pairs the states activate."""
    slots: int
    """Distinct table slots those tiles land in."""

    @property
    def collisions(self) -> int:
        """Tiles that found their slot already taken by another tile: ``tiles - slots``."""
        return self.tiles - self.slots


class TileCoder:
    """Map states, shape (..., d), to the indices of their active tiles, shape (..., n_tilings).

    Parameters
    ----------
    low, high : array_like, shape (d,)
        The box that the tilings cover, per dimension (finite, low < high).
        States outside it are clipped to it.
    n_tilings : int
        Number of tilings n (Sutton and Barto recommend a power of two >= 4 d).
    tiles_per_dim : int or array_like of int, shape (d,)
        Tiles k across the box in each dimension (one tile more per tiling
        covers the offsets).
    offsets : {"asymmetric", "uniform"} or array_like, shape (n_tilings, d)
        Sutton and Barto's asymmetric displacements (1, 3, 5, ...), uniform
        ones, or explicit offsets in tile widths, each in [0, 1).
    hash_size : int, optional
        Hash the dense indices into a table of this many weights (None: the
        dense index, ``n_tilings * prod(tiles_per_dim + 1)`` features).

    Examples
    --------
    >>> coder = TileCoder([-1.2, -0.07], [0.6, 0.07], n_tilings=8, tiles_per_dim=8)
    >>> coder.n_features
    648
    >>> coder.indices([-0.5, 0.0]).tolist()
    [31, 112, 193, 274, 355, 436, 517, 598]
    """

    def __init__(self, low, high, n_tilings: int = 8, tiles_per_dim=8, offsets="asymmetric", hash_size=None):
        low = np.asarray(low, dtype=np.float64)
        high = np.asarray(high, dtype=np.float64)
        if low.ndim != 1 or high.shape != low.shape or low.size == 0:
            raise ValueError(f"low and high must be 1-d of the same size d >= 1, got shapes {low.shape} and {high.shape}")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError(f"low and high must be finite, got low={low.tolist()}, high={high.tolist()}")
        if not np.all(low < high):
            bad = np.flatnonzero(~(low < high)).tolist()
            raise ValueError(f"low must be < high in every dimension; dimensions {bad} have low >= high "
                             f"(low={low.tolist()}, high={high.tolist()})")
        d = low.size
        self.n_tilings = integer(n_tilings, "n_tilings", 1, type_error=TypeError)
        tiles = np.asarray(tiles_per_dim)
        if tiles.ndim == 0:
            tiles = np.full(d, tiles)
        if tiles.shape != (d,):
            raise ValueError(f"tiles_per_dim must be an integer or have shape ({d},), got shape {tiles.shape}")
        self.tiles_per_dim = np.array([integer(v, "tiles_per_dim", 1, type_error=TypeError) for v in tiles.tolist()],
                                      dtype=np.int64)
        if isinstance(offsets, str):
            if offsets not in OFFSETS:
                raise ValueError(f"offsets must be one of {OFFSETS} or an array of shape (n_tilings, d), got {offsets!r}")
            table = asymmetric_offsets(self.n_tilings, d) if offsets == "asymmetric" else uniform_offsets(self.n_tilings, d)
        else:
            table = np.asarray(offsets, dtype=np.float64)
            if table.shape != (self.n_tilings, d):
                raise ValueError(f"offsets must have shape (n_tilings, d) = ({self.n_tilings}, {d}), got {table.shape}")
            if not np.all((table >= 0) & (table < 1)):
                raise ValueError("offsets are fractions of a tile width and must lie in [0, 1)")
        self.offsets = table
        self.offsets_name = offsets if isinstance(offsets, str) else "custom"
        self.low, self.high, self.d = low, high, d
        self.width = (high - low) / self.tiles_per_dim
        shape = self.tiles_per_dim + 1
        self.tiles_per_tiling = int(np.prod(shape))
        self.dense_features = self.n_tilings * self.tiles_per_tiling
        # ravel_multi_index by hand: strides of a C-ordered grid of `shape`
        self._strides = np.concatenate([np.cumprod(shape[::-1])[::-1][1:], [1]]).astype(np.int64)
        self._base = np.arange(self.n_tilings, dtype=np.int64) * self.tiles_per_tiling
        if hash_size is not None:
            hash_size = integer(hash_size, "hash_size", 1, type_error=TypeError)
        self.hash_size = hash_size

    @property
    def n_features(self) -> int:
        """Length of the feature vector: the hash table's size, or the dense index count."""
        return self.dense_features if self.hash_size is None else self.hash_size

    def __repr__(self):
        k = self.tiles_per_dim.tolist()
        tiles = k[0] if len(set(k)) == 1 else k
        hashed = "" if self.hash_size is None else f", hash_size={self.hash_size}"
        return (f"TileCoder(d={self.d}, n_tilings={self.n_tilings}, tiles_per_dim={tiles}, "
                f"offsets={self.offsets_name!r}{hashed}; {self.n_features} features)")

    def _check(self, states) -> np.ndarray:
        s = np.asarray(states, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != self.d:
            raise ValueError(f"states must have shape (..., {self.d}) for this {self.d}-d tile coder, "
                             f"got shape {s.shape}")
        if np.isnan(s).any():
            raise ValueError("states contain NaN")
        return s

    def coordinates(self, states) -> np.ndarray:
        """Integer tile coordinates in each tiling, shape (..., n_tilings, d), each in [0, tiles_per_dim]."""
        s = np.clip(self._check(states), self.low, self.high)
        scaled = (s - self.low) / self.width  # in tile widths, in [0, k]
        return np.floor(scaled[..., None, :] + self.offsets).astype(np.int64)

    def dense_indices(self, states) -> np.ndarray:
        """Indices before hashing, shape (..., n_tilings), in [0, dense_features).

        The same numbers as ``coordinates(states) @ strides + base``, computed one
        dimension at a time over the whole batch (numpy is slow on an innermost
        axis of length d): the clip, the scaling, the offset and the floor are
        the same operations, and the sum of integer-valued floats is exact.
        """
        s = self._check(states)
        lead, flat = s.shape[:-1], s.reshape(-1, self.d)
        out = np.empty((self.n_tilings, flat.shape[0]))
        out[:] = self._base[:, None]
        for i in range(self.d):
            column = np.minimum(np.maximum(flat[:, i], self.low[i]), self.high[i])
            scaled = (column - self.low[i]) / self.width[i]
            out += np.floor(scaled + self.offsets[:, i, None]) * float(self._strides[i])
        return out.T.astype(np.int64).reshape(lead + (self.n_tilings,))

    def indices(self, states) -> np.ndarray:
        """The active features of each state, shape (..., n_tilings), int64 in [0, n_features).

        Tiling ``t``'s feature comes ``t``-th. Without hashing, tiling ``t``'s
        features are ``t * tiles_per_tiling`` to ``(t + 1) * tiles_per_tiling - 1``,
        so the ``n_tilings`` indices of one state are distinct.
        """
        dense = self.dense_indices(states)
        if self.hash_size is None:
            return dense
        return (_splitmix64(dense) % np.uint64(self.hash_size)).astype(np.int64)

    def features(self, states) -> np.ndarray:
        """The binary feature vectors, shape (..., n_features) (ones at :meth:`indices`; a count where hashed tiles share a slot)."""
        idx = self.indices(states)
        out = np.zeros(idx.shape[:-1] + (self.n_features,))
        flat = out.reshape(-1, self.n_features)
        rows = np.repeat(np.arange(flat.shape[0]), self.n_tilings)
        np.add.at(flat, (rows, idx.reshape(-1)), 1.0)
        return out

    def collisions(self, states) -> Collisions:
        """Count the tiles of ``states`` (shape (..., d)) that share a hashed slot with another tile.

        Without hashing there are none (``slots == tiles``).
        """
        dense = np.unique(self.dense_indices(states))
        if self.hash_size is None:
            return Collisions(int(dense.size), int(dense.size))
        slots = np.unique(_splitmix64(dense) % np.uint64(self.hash_size))
        return Collisions(int(dense.size), int(slots.size))
