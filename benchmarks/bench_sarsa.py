"""Speed of value-based control (``cartpole_course.rl``: TileCoder, train_sarsa, train_sarsa_batched).

Run with ``.venv/bin/python benchmarks/bench_sarsa.py`` (``--seeds 100`` for the
whole of Figure 10.4; the default, 10 seeds, takes a few minutes on 2 cores).
Prints, all measured in this run:

1. Tile coding throughput, in states per second: ``TileCoder.indices`` on a
   batch of MountainCar states against a pure-Python loop over the states,
   the tilings and the dimensions (the same indices; checked).
2. Figure 10.4's sweep (5 values of n x 8 step sizes x S runs x 50 episodes):
   the whole sweep as one batch (``train_sarsa_batched``), against a
   one-run-at-a-time Python loop (``train_sarsa``, Gymnasium's MountainCar)
   timed on a sample of the same runs, and the ratio per run. The goal: the
   100-run sweep in at most 3 minutes on this 2-core machine (the stored study
   ``sarsa_sweep`` records its own wall time).

Speeds are printed, never asserted.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cartpole_course.studies.value_based import sweep_configs
from cartpole_course.rl import TileCoder, train_sarsa, train_sarsa_batched


def python_tiles(state, low, high, n_tilings, tiles):
    """One state's indices, the way a per-state implementation writes it: loops and math.floor."""
    d = len(state)
    out = []
    stride = tiles + 1
    for t in range(n_tilings):
        index = 0
        for i in range(d):
            s = min(max(state[i], low[i]), high[i])
            width = (high[i] - low[i]) / tiles
            offset = ((2 * i + 1) * t % n_tilings) / n_tilings
            index = index * stride + math.floor((s - low[i]) / width + offset)
        out.append(t * stride ** d + index)
    return out


def bench_tiles(n_states=100_000):
    low, high = [-1.2, -0.07], [0.6, 0.07]
    coder = TileCoder(low, high, 8, 8)
    states = np.random.default_rng(0).uniform(low, high, size=(n_states, 2))
    coder.indices(states[:10])
    start = time.perf_counter()
    fast = coder.indices(states)
    t_np = time.perf_counter() - start
    sample = states[: n_states // 20].tolist()
    start = time.perf_counter()
    slow = [python_tiles(s, low, high, 8, 8) for s in sample]
    t_py = time.perf_counter() - start
    assert np.array_equal(np.array(slow), fast[: len(sample)]), "the two implementations disagree"
    r_np, r_py = n_states / t_np, len(sample) / t_py
    print(f"1. tile coding, 8 tilings of 8 x 8: numpy {r_np:,.0f} states/s, pure Python {r_py:,.0f} states/s, "
          f"ratio {r_np / r_py:.0f}x")


def bench_sweep(seeds, loop_runs):
    configs = sweep_configs(range(seeds))
    wall, cpu = time.perf_counter(), time.process_time()
    results = train_sarsa_batched(configs)
    t_batch, c_batch = time.perf_counter() - wall, time.process_time() - cpu
    steps = sum(int(r.episode_lengths.sum()) for r in results)
    rng = np.random.default_rng(0)
    sample = rng.choice(len(configs), size=min(loop_runs, len(configs)), replace=False)
    wall, cpu = time.perf_counter(), time.process_time()
    loop_steps = 0
    for i in sample:
        r = train_sarsa(configs[i])
        assert np.array_equal(r.episode_lengths, results[i].episode_lengths)
        loop_steps += int(r.episode_lengths.sum())
    t_loop, c_loop = time.perf_counter() - wall, time.process_time() - cpu
    batch_rate, loop_rate = steps / c_batch, loop_steps / c_loop  # steps per CPU second: contention-proof
    print(f"2. Figure 10.4 sweep, {len(configs)} runs x 50 episodes ({steps:,} steps): one batch {t_batch:.1f} s wall, "
          f"{c_batch:.1f} s CPU ({batch_rate:,.0f} steps per CPU second)")
    print(f"   one run at a time, {len(sample)} of the same runs ({loop_steps:,} steps): {t_loop:.1f} s wall, "
          f"{c_loop:.1f} s CPU ({loop_rate:,.0f} steps per CPU second); the batch is {batch_rate / loop_rate:.1f}x "
          f"faster per step")
    full = 50.57e6  # steps of the stored 100-run sweep (results/sarsa_sweep)
    print(f"   the 100-run sweep ({full / 1e6:.1f} M steps) would take {full / loop_rate / 60:.0f} CPU minutes one run "
          f"at a time, and {full / batch_rate / 60:.1f} CPU minutes at this batch's rate ({full / batch_rate / 120:.1f} "
          f"min wall on two free cores; goal: 3 min)")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="runs per (n, alpha) of the sweep (100: the whole figure)")
    parser.add_argument("--loop-runs", type=int, default=12, help="runs timed one at a time")
    args = parser.parse_args(argv)
    bench_tiles()
    bench_sweep(args.seeds, args.loop_runs)


if __name__ == "__main__":
    main()
