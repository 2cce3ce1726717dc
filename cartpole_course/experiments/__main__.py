"""``python -m cartpole_course.experiments NAME [--full] [--out DIR]``."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from . import studies


def main(argv=None) -> int:
    known = studies()
    parser = argparse.ArgumentParser(
        prog="python -m cartpole_course.experiments",
        description="Run one of the course's studies at the book's budget or at full size.",
    )
    parser.add_argument("name", nargs="?", help="the study: " + ", ".join(sorted(known)))
    parser.add_argument("--full", action="store_true", help="the report's full size (slow)")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("_build/experiments"),
                        help="where results are written (default: _build/experiments)")
    parser.add_argument("--list", action="store_true", help="list the studies and exit")
    args = parser.parse_args(argv)
    if args.list or args.name is None:
        for name in sorted(known):
            doc = (known[name].__doc__ or "").strip().splitlines()
            print(f"{name:20s} {doc[0] if doc else ''}")
        return 0
    if args.name not in known:
        parser.error(f"unknown study {args.name!r}; known: {', '.join(sorted(known))}")
    out = args.out / args.name / ("full" if args.full else "book")
    out.mkdir(parents=True, exist_ok=True)
    summary = known[args.name](full=args.full, out=out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(json.dumps(summary, indent=2, default=float))
    print(f"results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
