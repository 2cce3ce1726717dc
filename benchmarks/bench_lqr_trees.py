"""Benchmark: the LQR-tree chapter's build, the tree policy's basin map, and batched falsification.

1. Building the chapter's tree (``cartpole_course.studies.lqr_trees.BUILD``), wall and CPU time
   (goal: at most 3 minutes on the course's 2-core machine).
2. The tree policy's 101 x 101 x 500-step basin map (goal: at most 5 s), beside the clamped LQR's
   map in the same process (the reference: the cheapest policy there is).
3. Falsifying rollouts (``lqr_trees_build.run_tree``) of a batch of sampled states, as one batch
   against one rollout at a time (timed on a subset and extrapolated; the outcomes must agree).

    .venv/bin/python benchmarks/bench_lqr_trees.py [--skip-build] [--samples 200] [--subset 20]

Wall times on a shared machine are noisy; CPU times (``time.process_time``) and the ratios are
printed as well.
"""

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cartpole_course import linear_policy  # noqa: E402
from cartpole_course.basins import basin_of_attraction  # noqa: E402
from cartpole_course.studies import load_results  # noqa: E402
from cartpole_course.studies.lqr_trees import BUILD, FORCE_LIMIT, PARAMS, REGION, blog_gain, grid  # noqa: E402
from cartpole_course.lqr_trees import LQRTree, build_tree  # noqa: E402
from cartpole_course.lqr_trees_build import run_tree  # noqa: E402


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-build", action="store_true", help="do not time the build (about 1-3 min)")
    ap.add_argument("--samples", type=int, default=200, help="states in the falsification batch")
    ap.add_argument("--subset", type=int, default=20, help="of them, run one at a time")
    args = ap.parse_args()

    if not args.skip_build:
        tree, wall, cpu = timed(lambda: build_tree(PARAMS, FORCE_LIMIT, REGION, 0, **BUILD))
        print(f"build        : {tree.n_branches} branches, {tree.n_nodes} nodes, {tree.info['rounds']} rounds: "
              f"{wall:.1f} s wall, {cpu:.1f} s CPU (goal <= 180 s)")
    tree = LQRTree.load(load_results("lqr_trees").file("tree.npz"))

    th, om = grid(101)
    ref, w_ref, c_ref = timed(lambda: basin_of_attraction(linear_policy(blog_gain()), th, om, PARAMS, steps=500,
                                                          force_limit=FORCE_LIMIT))
    best = []
    for _ in range(2):
        b, w, c = timed(lambda: basin_of_attraction(tree.policy, th, om, PARAMS, steps=500, force_limit=FORCE_LIMIT))
        best.append((w, c))
    w, c = min(best)
    print(f"basin map    : tree policy 101 x 101 x 500 steps: {w:.2f} s wall, {c:.2f} s CPU (goal <= 5 s); "
          f"clamped LQR {w_ref:.2f} s wall, {c_ref:.2f} s CPU; ratio tree / LQR = {c / c_ref:.1f}x (CPU)")

    rng = np.random.default_rng(0)
    states = rng.uniform(REGION[0], REGION[1], size=(args.samples, 4))
    run, w_batch, c_batch = timed(lambda: run_tree(tree, states, 1000))
    sub = states[:args.subset]

    def one_by_one():
        return [run_tree(tree, s[None], 1000).success[0] for s in sub]

    single, w_loop, c_loop = timed(one_by_one)
    assert np.array_equal(np.array(single), run.success[:args.subset]), "batched and single rollouts disagree"
    per = args.samples / args.subset
    print(f"falsification: {args.samples} rollouts of <= 1000 steps as one batch: {w_batch:.2f} s wall, "
          f"{c_batch:.2f} s CPU; one at a time (timed on {args.subset}, EXTRAPOLATED): {w_loop * per:.1f} s wall, "
          f"{c_loop * per:.1f} s CPU; ratio = {c_loop * per / c_batch:.0f}x (CPU); outcomes agree on the subset")


if __name__ == "__main__":
    main()
