"""LQR-trees (Tedrake 2009; report 003): a tree of funnels around trajectories that all end in the goal's LQR.

* :mod:`~cartpole_course.lqr_trees.tree`: the tree as data (:class:`LQRTree`,
  its funnels' quadratic forms, saving and loading) and :class:`TreePolicy`,
  the controller that follows it;
* :mod:`~cartpole_course.lqr_trees.build`: :func:`build_tree`, which grows a
  tree by falsification;
* :mod:`~cartpole_course.lqr_trees.tvlqr`: time-varying LQR along a trajectory;
* :mod:`~cartpole_course.lqr_trees.plan`: the swing-up plans the branches start from;
* :mod:`~cartpole_course.lqr_trees.reach`, :mod:`~cartpole_course.lqr_trees.energy`:
  what a tree (or any controller) can reach in a given time;
* :mod:`~cartpole_course.lqr_trees.variant`: report 003's nearest-point variant.

The layer: above :mod:`cartpole_course.system` and :mod:`cartpole_course.control`,
below :mod:`cartpole_course.compare` and the studies.
"""

import importlib

from .tree import FORMAT_VERSION, LQRTree, TreeFileError, TreePolicy, quadratic_forms

__all__ = ["FORMAT_VERSION", "LQRTree", "TreePolicy", "TreeFileError", "build_tree", "quadratic_forms"]


def __getattr__(name: str):
    # the builder loads on first use: reading a stored tree needs none of its machinery
    if name == "build_tree":
        return importlib.import_module(".build", __name__).build_tree
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
