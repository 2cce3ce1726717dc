"""Speed of the blog's actor-critic trainer (``cartpole_course.rl.actor_critic``).

Run with ``.venv/bin/python benchmarks/bench_actor_critic.py`` (a few minutes;
``--epochs N`` for a longer sample, ``--full`` to time one whole full-size
seed). Prints, all measured in this run, on one torch thread:

1. the trainer, one seed (m = 128 rollouts to depth 1000 in one vector
   environment, one update per network per epoch): environment steps per
   second, CPU and wall time per epoch, and the time a full-size seed (500
   epochs, at most 64 M steps) would take at that rate. Goal: 3 minutes.
2. the batched trainer, five seeds in one process: the same figures. Goal:
   8 minutes for five full-size seeds.
3. the reference: the vector environment alone (``CartPoleVecEnv``) with the
   same number of lanes and fixed actions, and the trainer's rate as a
   fraction of it; and the ablation's cost (the environment steps that
   ``results/ac_ablation`` records, at the rate measured here, on one and on
   two processes). Goal: 20 minutes.
4. the naive loop the blog's Julia code writes: one rollout at a time, one
   single environment step and one forward pass per step, then one gradient
   per sample (two backward passes per step), accumulated. Environment steps
   per second, and the ratio of the trainer's rate to it.

The epochs timed start from the stored stabilised policies of ``results/ac_blog``
when they exist (so that every rollout reaches depth 1000, as in most of a
full run); otherwise from fresh weights (shorter rollouts). The machine's load
average is printed: on a shared machine the wall times mean little, so CPU
times (``time.process_time``) are printed too. Speeds are printed, never
asserted.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import gymnasium
import numpy as np
import torch

from cartpole_course.rl import sample_actions
from cartpole_course.rl.actor_critic import (ActorCriticConfig, DepthStats, MLPPolicy, ValueNetwork, epoch_update,
                                             make_optimizers, train)
from cartpole_course.rl.actor_critic_batched import train_batched

FULL_EPOCHS, FULL_STEPS = 500, 500 * 128 * 1000


def _clock():
    return time.perf_counter(), time.process_time()


def _since(t):
    w, c = _clock()
    return w - t[0], c - t[1]


def _warm_policy(seed):
    """The stored stabilised policy of seed ``seed`` (balances to depth 1000), or None."""
    try:
        from cartpole_course.studies import load_results
        from cartpole_course.stored import actor_critic_runs as stored_runs

        runs = stored_runs(load_results("ac_blog"), "stabilised")
        return runs["policies"][seed], runs["values"][seed]
    except (FileNotFoundError, KeyError, IndexError):
        return None


def bench_trainer(epochs, seeds):
    cfg = ActorCriticConfig.stabilised(epochs=epochs, progress=False)
    t = _clock()
    if len(seeds) == 1:
        res = train(cfg, seed=seeds[0])
        steps = res.env_steps
        depth = res.mean_depth.mean()
    else:
        res = train_batched(cfg, seeds=seeds)
        steps = int(res.env_steps.sum())
        depth = res.mean_depth.mean()
    wall, cpu = _since(t)
    rate = steps / wall
    full = FULL_STEPS * len(seeds) / (steps / cpu)
    print(f"  {len(seeds)} seed(s), {epochs} epochs from fresh weights (mean depth {depth:.0f}): {steps:,} steps, "
          f"wall {wall:.1f} s, CPU {cpu:.1f} s")
    print(f"    {rate:,.0f} env steps/s (wall), {steps / cpu:,.0f} per CPU second; a full-size run of "
          f"{len(seeds)} seed(s) at full depth: {full / 60:.1f} CPU minutes")
    return steps / cpu


def naive_rollout(policy, value, env, rng, gamma, depth):
    """One rollout, one step at a time, then the blog's per-sample gradients (accumulated)."""
    obs, _ = env.reset(seed=int(rng.integers(2**31)))
    states, actions, rewards = [], [], []
    for _ in range(depth):
        with torch.no_grad():
            probs = policy.probabilities(torch.from_numpy(obs)[None]).numpy()
        a = int(sample_actions(probs, rng.random(1))[0])
        states.append(obs)
        actions.append(a)
        obs, r, terminated, truncated, _ = env.step(a)
        rewards.append(r)
        if terminated or truncated:
            break
    params_pi, params_u = list(policy.parameters()), list(value.parameters())
    grad_pi = [torch.zeros_like(p) for p in params_pi]
    grad_u = [torch.zeros_like(p) for p in params_u]
    r_togo = 0.0
    for d in range(len(rewards) - 1, -1, -1):  # the blog's loop, one sample at a time
        v = torch.from_numpy(states[d])[None]
        r_togo = rewards[d] + gamma * r_togo
        u = value(v)[0]
        A = r_togo - float(u.detach())
        logp = torch.log_softmax(policy(v), -1)[0, actions[d]]
        g_pi = torch.autograd.grad(A * gamma ** d * logp, params_pi)
        g_u = torch.autograd.grad(torch.nn.functional.huber_loss(u, torch.tensor(r_togo, dtype=torch.float32)),
                                  params_u)
        for acc, g in zip(grad_pi, g_pi):
            acc.sub_(g)
        for acc, g in zip(grad_u, g_u):
            acc.add_(g)
    return len(rewards)


def bench_naive(rollouts):
    cfg = ActorCriticConfig.stabilised()
    warm = _warm_policy(0)
    gen = torch.Generator().manual_seed(0)
    policy, value = warm if warm else (MLPPolicy(5, generator=gen), ValueNetwork(5, generator=gen))
    task = cfg.task
    env = gymnasium.make("cartpole_course/CartPole-v1", task=task)
    rng = np.random.default_rng(0)
    t = _clock()
    steps = sum(naive_rollout(policy, value, env, rng, cfg.gamma, cfg.depth) for _ in range(rollouts))
    wall, cpu = _since(t)
    print(f"  naive loop ({'stored stabilised' if warm else 'fresh'} policy): {rollouts} rollouts, {steps:,} steps, "
          f"wall {wall:.1f} s, CPU {cpu:.1f} s: {steps / cpu:,.0f} env steps per CPU second; a full-size seed: "
          f"{FULL_STEPS / (steps / cpu) / 3600:.0f} CPU hours")
    return steps / cpu


def bench_vecenv(lanes, steps=1000):
    """Environment steps per CPU second of the vector environment alone (no policy, no update)."""
    from cartpole_course.rl.vecenv import CartPoleVecEnv

    env = CartPoleVecEnv(lanes, task=ActorCriticConfig.stabilised().task, autoreset_mode="next_step")
    env.reset(seed=0)
    actions = np.ones(lanes, dtype=np.int64)
    t = _clock()
    for _ in range(steps):
        env.step(actions)
    wall, cpu = _since(t)
    return lanes * steps / cpu


def ablation_projection(rate):
    """CPU seconds that ``ac_ablation``'s stored environment steps take at ``rate`` steps per CPU second."""
    try:
        from cartpole_course.studies import load_results

        stored = load_results("ac_ablation")
    except FileNotFoundError:
        return None
    steps = sum(sum(m["env_steps_per_seed"]) for m in stored.summary["metrics"].values())
    return steps, steps / rate


def bench_warm_epochs(epochs, n_seeds):
    """Epochs at full depth: the stored stabilised policies, timed through the same update."""
    from cartpole_course.rl.runtime import keep_freed_memory

    keep_freed_memory()  # as the trainers do
    warm = [_warm_policy(k) for k in range(n_seeds)]
    if any(w is None for w in warm):
        return None
    from cartpole_course.rl.actor_critic import act_probabilities, acting_layers
    from cartpole_course.rl.batched import StackedPolicy
    from cartpole_course.rl.vecenv import CartPoleVecEnv

    cfg = ActorCriticConfig.stabilised()
    m, D = cfg.rollouts, cfg.depth
    policies = [w[0] for w in warm]
    values = [w[1] for w in warm]
    opts = [make_optimizers(cfg, p, v) for p, v in zip(policies, values)]
    stats = [DepthStats(D) for _ in policies]
    stack = StackedPolicy(policies)
    acting = acting_layers(stack.weights, stack.biases, stacked=True)
    env = CartPoleVecEnv(n_seeds * m, task=cfg.task, autoreset_mode="disabled")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps, t = 0, _clock()
    update_cpu = 0.0
    for _ in range(epochs):
        obs = env.reset()[0].reshape(n_seeds, m, -1)
        buf_o = np.zeros((D + 1, n_seeds, m, obs.shape[-1]), dtype=np.float32)
        buf_a = np.zeros((D, n_seeds, m), dtype=np.int64)
        buf_r = np.zeros((D, n_seeds, m))
        buf_alive = np.zeros((D, n_seeds, m), dtype=bool)
        buf_term = np.zeros((D, n_seeds, m), dtype=bool)
        alive = np.ones((n_seeds, m), dtype=bool)
        T = D
        for step in range(D):
            probs = act_probabilities(torch.tensor(obs), acting).numpy()
            a = sample_actions(probs, rng.random((n_seeds, m)))
            buf_o[step], buf_a[step], buf_alive[step] = obs, a, alive
            o, r, term, trunc, _ = env.step(a.reshape(-1))
            obs = o.reshape(n_seeds, m, -1)
            buf_r[step] = r.reshape(n_seeds, m)
            buf_term[step] = term.reshape(n_seeds, m) & alive
            alive = alive & ~(term | trunc).reshape(n_seeds, m)
            if not alive.any():
                T = step + 1
                break
        buf_o[T] = obs
        steps += int(buf_alive[:T].sum())
        c = time.process_time()
        for k in range(n_seeds):
            epoch_update(cfg, policies[k], values[k], opts[k], stats[k], buf_o[:T + 1, k], buf_a[:T, k], buf_r[:T, k],
                         buf_alive[:T, k], buf_term[:T, k])
            stack.set_policy(k, policies[k])
        update_cpu += time.process_time() - c
    wall, cpu = _since(t)
    per_cpu = steps / cpu
    print(f"  {n_seeds} stored stabilised seed(s), {epochs} epochs at depth {steps / epochs / n_seeds / m:.0f}: "
          f"{steps:,} steps, wall {wall:.1f} s, CPU {cpu:.1f} s ({100 * update_cpu / cpu:.0f} % in the updates)")
    print(f"    {steps / wall:,.0f} env steps/s (wall), {per_cpu:,.0f} per CPU second; {FULL_EPOCHS} such epochs: "
          f"{FULL_EPOCHS * cpu / epochs / 60:.1f} CPU minutes (goal: {3 if n_seeds == 1 else 8} minutes)")
    return per_cpu


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=3, help="epochs timed per measurement")
    parser.add_argument("--naive-rollouts", type=int, default=2)
    parser.add_argument("--full", action="store_true", help="also time one whole full-size seed (500 epochs)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; torch threads 1")
    print("1-2. the trainer")
    rates = {}
    for n in (1, 5):
        rates[n] = bench_warm_epochs(args.epochs, n) or bench_trainer(args.epochs, list(range(n)))
    print("3. the reference: the vector environment alone, same lanes, fixed actions")
    for n in (1, 5):
        env_rate = bench_vecenv(n * 128)
        print(f"  {n * 128} lanes: {env_rate:,.0f} env steps per CPU second; the trainer ({n} seed(s)) runs at "
              f"{rates[n] / env_rate:.1%} of it ({env_rate / rates[n]:.1f}x slower: the policy and the update)")
    proj = ablation_projection(rates[5])
    if proj:
        steps, cpu_s = proj
        print(f"  ac_ablation ({steps:,} stored env steps) at the five-seed rate: {cpu_s / 60:.1f} CPU minutes on one "
              f"process, {cpu_s / 120:.1f} min on two (--jobs 2; its 35 runs split 18 + 17; goal: 20 minutes; "
              f"stored: 5,851 s on one)")
    print("4. the naive loop (the blog's: one rollout and one sample at a time)")
    naive = bench_naive(args.naive_rollouts)
    print(f"  trainer / naive, env steps per CPU second: one seed {rates[1] / naive:.0f}x, "
          f"five seeds batched {rates[5] / naive:.0f}x")
    if args.full:
        t = _clock()
        res = train(replace(ActorCriticConfig.stabilised(), progress=True), seed=0)
        wall, cpu = _since(t)
        print(f"  one full-size seed: {res.env_steps:,} steps, wall {wall / 60:.1f} min, CPU {cpu / 60:.1f} min")


if __name__ == "__main__":
    main()
