"""Benchmark: one forward-search decision (12^4 macro sequences), batched tree against a Python loop.

The batched search simulates the tree level by level as one batch, sharing
prefixes (12 + 144 + 1,728 + 20,736 branches of 50 steps = 1.13 M state-steps).
The reference, measured in the same run: every sequence simulated on its own,
one Python call per macro (4 x 50 = 200 steps per sequence, 4.1 M state-steps
in all). The loop is timed on a seeded random subset and extrapolated to all
20,736 sequences; the output says so.

    .venv/bin/python benchmarks/bench_search.py [--decisions 3] [--subset 200]
"""

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cartpole_course import CartPoleParams  # noqa: E402
from cartpole_course.search import (  # noqa: E402
    MACRO_STEPS,
    forward_search,
    reference_gains,
    sequence_values_loop,
    swing_up,
)

PARAMS = CartPoleParams.blog()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=3, help="batched decisions to time")
    ap.add_argument("--subset", type=int, default=200, help="sequences timed in the Python loop")
    args = ap.parse_args()
    gains = reference_gains(PARAMS)
    m, depth = len(gains), 4
    n_seq = m**depth
    shared = MACRO_STEPS * sum(m**k for k in range(1, depth + 1))
    state = np.array([0.0, 0.0, np.pi, 0.0])

    times = []
    for _ in range(args.decisions):
        d = forward_search(state, PARAMS, gains, depth=depth)
        times.append(d.elapsed)
    t_batch = float(np.median(times))
    print(f"batched tree : {n_seq} sequences, {shared:,} state-steps, "
          f"median {t_batch:.3f} s per decision over {args.decisions} (best first macro {d.best_index})")

    rng = np.random.default_rng(0)
    subset = [tuple(q) for q in rng.integers(0, m, size=(args.subset, depth))]
    t0 = time.perf_counter()
    loop = sequence_values_loop(state, subset, PARAMS, gains)
    t_loop = (time.perf_counter() - t0) / len(subset) * n_seq
    np.testing.assert_allclose(loop, [d.values[q] for q in subset], atol=1e-9)
    print(f"python loop  : {args.subset} sequences timed, EXTRAPOLATED to {n_seq}: {t_loop:.1f} s per decision "
          f"({n_seq * depth * MACRO_STEPS:,} state-steps)")
    print(f"ratio loop / batched = {t_loop / t_batch:.0f}x  (values agree to 1e-9 on the subset)")

    r = swing_up(state, 20, PARAMS, gains)
    print(f"swing-up, 20 decisions: median {np.median(r.decision_times):.3f} s, "
          f"max {r.decision_times.max():.3f} s per decision; goal < 1 s on one core")


if __name__ == "__main__":
    main()
