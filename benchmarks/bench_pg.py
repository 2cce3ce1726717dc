"""Speed of report 004's policy-gradient agents: seeds stacked in one batch against one seed at a time.

Run with ``.venv/bin/python benchmarks/bench_pg.py`` (about 2 minutes on 2
cores; ``--episodes N`` for another size). Prints, all measured in this run:

1. For one-step actor-critic and REINFORCE with a learned baseline (per-step
   updates) on Gymnasium's ``CartPole-v1``, S = 10 seeds for ``--episodes``
   episodes: the stacked run (``train(seeds=range(10))``, one batch) and the
   same ten seeds one at a time (``train(seeds=[k])``, the naive loop). Both
   give the same returns (checked), so the ratio of their environment steps
   per CPU second is the speed-up of stacking. CPU seconds, not wall time:
   the figures do not depend on what else the machine runs.
2. The reference: Gymnasium's own environment (``gymnasium.make(env_id)``,
   one step at a time with fixed actions, as the agents step it), its steps
   per CPU second, and the stacked agent's rate as a fraction of it.
3. The CPU time that report 004's size would take at the measured rate:
   10 seeds x 300 episodes, with the seeds that learn playing 500-step
   episodes (an upper bound: about 1.5 M environment steps per agent).

Speeds are printed, never asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cartpole_course.rl.one_step_ac import OneStepACConfig, train as train_ac
from cartpole_course.rl.reinforce_baseline import ReinforceBaselineConfig, train as train_rb

AGENTS = {
    "one-step actor-critic": (train_ac, OneStepACConfig, dict(learning_rate=0.005)),
    "REINFORCE with baseline": (train_rb, ReinforceBaselineConfig, dict(learning_rate=0.01)),
}


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def env_rate(env_id: str, steps: int = 20000) -> float:
    """Environment steps per CPU second of Gymnasium's ``env_id`` alone (fixed action, reset when done)."""
    import gymnasium

    env = gymnasium.make(env_id)
    env.reset(seed=0)
    c0 = time.process_time()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            env.reset()
    return steps / (time.process_time() - c0)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="training episodes per seed (default 20)")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--env", default="CartPole-v1", help="CartPole-v1 or Acrobot-v1")
    args = parser.parse_args(argv)
    seeds = list(range(args.seeds))
    print(f"{len(seeds)} seeds x {args.episodes} episodes of {args.env}, report 004's networks (2 x 128 ReLU)")
    print(f"{'agent':26s} {'run':>16s} {'env steps':>10s} {'CPU s':>7s} {'wall s':>7s} {'steps/CPU s':>12s}")
    for name, (train, cls, fields) in AGENTS.items():
        cfg = cls(episodes=args.episodes, progress=False, env_id=args.env, **fields)
        stacked, c_s, w_s = _timed(lambda: train(cfg, seeds=seeds))
        alone, c_a, w_a = [], 0.0, 0.0
        for k in seeds:
            r, c, w = _timed(lambda: train(cfg, seeds=[k]))
            alone.append(r)
            c_a, w_a = c_a + c, w_a + w
        same = all(np.array_equal(stacked.episode_returns[i], r.episode_returns[0]) for i, r in enumerate(alone))
        steps = stacked.env_steps
        rate_s, rate_a = steps / c_s, steps / c_a
        print(f"{name:26s} {'stacked (1 batch)':>16s} {steps:10d} {c_s:7.1f} {w_s:7.1f} {rate_s:12.0f}")
        print(f"{'':26s} {'one at a time':>16s} {steps:10d} {c_a:7.1f} {w_a:7.1f} {rate_a:12.0f}")
        print(f"{'':26s} stacking: {rate_s / rate_a:.1f} x the steps per CPU second; same returns: {same}")
        reference = env_rate(cfg.env_id)
        print(f"{'':26s} Gymnasium's {cfg.env_id} alone: {reference:,.0f} steps per CPU second; the stacked agent "
              f"runs at {rate_s / reference:.1%} of it (the per-step update of S networks costs the rest)")
        upper = 10 * 300 * 500
        print(f"{'':26s} report 004's size (10 seeds x 300 episodes, <= {upper / 1e6:.1f} M steps): "
              f"<= {upper / rate_s / 60:.0f} CPU min stacked, at this run's rate")


if __name__ == "__main__":
    main()
