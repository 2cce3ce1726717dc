"""``python -m cartpole_course.rl ALGORITHM [--field value ...] [--save FILE]``: train one seed.

Every field of the algorithm's configuration dataclass with a plain type (int,
float, str, bool) is an option, for example::

    python -m cartpole_course.rl reinforce --seed 3 --episodes 300 --reward balance --save p.npz
    python -m cartpole_course.rl --list

An algorithm is listed in :data:`ALGORITHMS` as ``(module, config class, train
function)``; its ``train(config)`` returns a result with ``episode_returns``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import sys
import typing

#: name -> (module of cartpole_course.rl, configuration class, training function)
ALGORITHMS = {
    "reinforce": ("reinforce", "ReinforceConfig", "train"),
    "sarsa": ("sarsa", "SarsaConfig", "train"),
    "actor_critic": ("actor_critic", "ActorCriticConfig", "train"),
    "one_step_ac": ("one_step_ac", "OneStepACConfig", "train"),
    "reinforce_baseline": ("reinforce_baseline", "ReinforceBaselineConfig", "train"),
}


def _load(name):
    module, config, train = ALGORITHMS[name]
    mod = importlib.import_module(f"cartpole_course.rl.{module}")
    return getattr(mod, config), getattr(mod, train)


def _parser(config_cls, name) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m cartpole_course.rl {name}",
                                     description=(config_cls.__doc__ or "").strip().splitlines()[0])
    hints = typing.get_type_hints(config_cls)
    for f in dataclasses.fields(config_cls):
        kind = hints[f.name]
        default = f.default if f.default is not dataclasses.MISSING else None
        flag = f"--{f.name.replace('_', '-')}"
        if kind in (int, float, str):
            parser.add_argument(flag, type=kind, default=default)
        elif kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default)
    parser.add_argument("--save", metavar="FILE.npz",
                        help="save the trained policy to FILE.npz, a numpy .npz of its weights with a JSON "
                             "header (cartpole_course.rl.io; read back with load_policy)")
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "--list"):
        print("python -m cartpole_course.rl ALGORITHM [options]; algorithms:", ", ".join(sorted(ALGORITHMS)))
        return 0
    name, rest = argv[0], argv[1:]
    if name not in ALGORITHMS:
        print(f"unknown algorithm {name!r}; known: {', '.join(sorted(ALGORITHMS))}", file=sys.stderr)
        return 2
    config_cls, train = _load(name)
    parser = _parser(config_cls, name)
    args = vars(parser.parse_args(rest))
    save = args.pop("save")
    if save and not save.endswith(".npz"):   # refused before training, not after
        parser.error(f"--save {save}: a policy is saved as a numpy .npz archive; give a name ending in .npz")
    fields = {k: v for k, v in args.items() if v is not None}
    if "progress" in {f.name for f in dataclasses.fields(config_cls)}:
        fields.setdefault("progress", True if sys.stderr.isatty() else None)
    result = train(config_cls(**fields))
    returns = result.episode_returns.reshape(-1)  # (episodes,), or (1, episodes) from a multi-seed trainer
    last = returns[-100:]
    print(f"{len(returns)} episodes in {getattr(result, 'seconds', float('nan')):.1f} s; "
          f"mean return of the last {last.size}: {last.mean():.1f}; best {returns.max():.1f}")
    if save:
        from .io import save_policy

        best = getattr(result, "best_policy", None)
        save_policy(result.policy if best is None else best, save)
        print(f"saved to {save}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
