"""Speed and sample efficiency of the RL machinery (``cartpole_course.rl``).

Run with ``make bench`` or ``.venv/bin/python benchmarks/bench_rl.py`` (about 4
minutes on 2 cores; ``--study-episodes 200`` for a shorter, partial study).
Prints, all measured in this run:

1. ``CartPoleVecEnv`` against Gymnasium's ``CartPoleVectorEnv``: environment
   steps per second with random actions (best of several interleaved repeats).
2. The random baseline: episode length over 1000 seeded episodes.
3. Training speed: environment steps per second of the naive loop (one seed,
   one Gymnasium env, one step at a time: ``rl.train``) against the batched
   trainer (``rl.train_batched``, 30 seeds in one process) on the same
   episodes budget, and their ratio.
4. The 30-seed REINFORCE study, 1000 episodes of up to 500 steps each
   (``rl.train_parallel`` over the machine's cores). Goal: under 3 minutes on
   2 cores.
5. Sample efficiency: of 10 seeds trained for 500 episodes (evaluated every 10
   episodes on 10 episodes), how many reach a mean evaluation return of 475,
   and the median number of training episodes, for the sampled policy and for
   its greedy (most probable action) version. Goal: 9 of 10 within 300.

Speeds are printed, never asserted.
"""

from __future__ import annotations

import argparse
import time

import joblib
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

from cartpole_course.rl import (
    CartPoleVecEnv,
    ReinforceConfig,
    random_baseline,
    train,
    train_batched,
    train_parallel,
)


def bench_vecenv(sizes=(16, 128, 4096), repeats=5, target_steps=400_000):
    print("1. vector env, random actions: environment steps per second")
    print(f"{'envs':>6} | {'ours':>10} {'gymnasium':>10} | ours/gym")
    for n in sizes:
        reps = max(100, target_steps // n)
        actions = np.random.default_rng(n).integers(0, 2, size=(reps, n))
        ours, theirs = CartPoleVecEnv(n), CartPoleVectorEnv(num_envs=n)
        ours.reset(seed=0)
        theirs.reset(seed=0)
        best = {"ours": np.inf, "gym": np.inf}
        for _ in range(repeats):
            for name, env in (("ours", ours), ("gym", theirs)):
                t = time.perf_counter()
                for k in range(reps):
                    env.step(actions[k])
                best[name] = min(best[name], time.perf_counter() - t)
        rate = {k: n * reps / v for k, v in best.items()}
        print(f"{n:>6} | {rate['ours']:>10.3e} {rate['gym']:>10.3e} | {rate['ours'] / rate['gym']:.2f}x")


def bench_random_baseline():
    batch = random_baseline(1000, seed=0)
    n = batch.lengths
    print(f"\n2. random policy, 1000 seeded episodes (seed 0): episode length mean {n.mean():.2f}, "
          f"std {n.std():.2f}, median {np.median(n):.0f}, max {n.max()}")


def bench_training_speed(episodes=150):
    cfg = ReinforceConfig(episodes=episodes, progress=False)
    naive = train(cfg, seed=0)
    naive_rate = naive.env_steps / naive.seconds
    batched = train_batched(cfg, seeds=range(30))
    rate = batched.env_steps / batched.seconds
    print(f"\n3. training speed, {episodes} episodes per seed (environment steps per second):")
    print(f"   naive loop, 1 seed, gymnasium.make env:      {naive_rate:>9.0f}  ({naive.env_steps} steps, "
          f"{naive.seconds:.1f} s)")
    print(f"   batched, 30 seeds in one process:           {rate:>9.0f}  ({batched.env_steps} steps, "
          f"{batched.seconds:.1f} s; {batched.env_steps / batched.batch_steps:.1f} envs per batched step)")
    print(f"   batched / naive: {rate / naive_rate:.1f}x")
    return naive_rate


def bench_study(episodes=1000, n_seeds=30, naive_rate=None):
    cfg = ReinforceConfig(episodes=episodes, max_episode_steps=500, progress=False)
    jobs = joblib.cpu_count()
    result = train_parallel(cfg, seeds=range(n_seeds), n_jobs=jobs)
    label = "" if episodes == 1000 else f" (PARTIAL: {episodes} of 1000 episodes; not the full study)"
    final = np.nanmean(result.episode_returns[:, -100:], axis=1)
    print(f"\n4. {n_seeds}-seed REINFORCE study, {episodes} episodes of up to 500 steps, "
          f"{jobs} joblib processes{label}:")
    print(f"   wall time {result.seconds:.1f} s (goal < 180 s); {result.env_steps} environment steps, "
          f"{result.env_steps / result.seconds:.0f} steps/s overall")
    if naive_rate:
        print(f"   the naive loop would need about {result.env_steps / naive_rate / 60:.1f} min for these steps")
    print(f"   mean training return over the last 100 episodes: median over seeds {np.median(final):.1f}, "
          f"min {final.min():.1f}, max {final.max():.1f}")


def bench_sample_efficiency(episodes=500, n_seeds=10):
    print(f"\n5. {n_seeds} seeds x {episodes} episodes, evaluation every 10 episodes (10 episodes, "
          "up to 500 steps): training episodes until the mean evaluation return >= 475")
    for greedy in (False, True):
        cfg = ReinforceConfig(episodes=episodes, eval_every=10, eval_episodes=10, eval_greedy=greedy,
                              progress=False)
        result = train_batched(cfg, seeds=range(n_seeds))
        reach = result.episodes_to_reach(475.0)
        hit = [r for r in reach if r is not None]
        within300 = sum(r <= 300 for r in hit)
        median = f"{np.median(hit):.0f}" if hit else "-"
        mode = "greedy policy " if greedy else "sampled policy"
        print(f"   {mode}: {len(hit)}/{n_seeds} reach 475 within {episodes} episodes, "
              f"{within300}/{n_seeds} within 300; median {median} episodes; per seed {reach} "
              f"({result.seconds:.1f} s)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study-episodes", type=int, default=1000,
                        help="episodes of the 30-seed study (default 1000, the full study)")
    args = parser.parse_args()
    bench_vecenv()
    bench_random_baseline()
    rate = bench_training_speed()
    bench_study(args.study_episodes, naive_rate=rate)
    bench_sample_efficiency()
