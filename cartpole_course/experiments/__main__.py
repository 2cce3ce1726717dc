"""``python -m cartpole_course.experiments [--list] [NAME [--full] [--out DIR] | NAME --seal]``."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

from .._results import STUDY_NAMES, UnknownStudy, check_study_name


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="python -m cartpole_course.experiments",
        description="Run one of the course's studies, at the book's budget or at full size (into results/).",
    )
    parser.add_argument("name", nargs="?", help="the study: " + ", ".join(STUDY_NAMES))
    parser.add_argument("--full", action="store_true", help="full size, written to results/NAME (slow)")
    parser.add_argument("--out", type=pathlib.Path, default=None,
                        help="where to write (default: results/NAME with --full, else _build/experiments/NAME)")
    parser.add_argument("--list", action="store_true", help="list the studies and their budgets, and exit")
    parser.add_argument("--seal", action="store_true",
                        help="add the SHA-256 digests to results/NAME/summary.json of a study stored before "
                             "--full wrote them (only for files that --full wrote and nobody edited)")
    args = parser.parse_args(argv)
    if args.name is not None and not args.list:
        try:  # the name first: an unknown one is refused before the studies (and torch) are imported
            check_study_name(args.name)
        except UnknownStudy as exc:
            parser.error(str(exc))
    from ._study import get_study, run_study, seal_stored, studies

    if args.list or args.name is None:
        for name, spec in studies().items():
            print(f"{name:22s} {spec.description}  [{spec.chapter}]")
            print(f"{'':22s}   book: {spec.book.describe()}")
            print(f"{'':22s}   full: {spec.full.describe()}")
        return 0
    if args.seal:
        summary = seal_stored(args.name, args.out)
        print(f"{args.name}: sealed {len(summary['integrity']['files'])} files")
        return 0
    size = "full" if args.full else "book"
    command = "python -m cartpole_course.experiments " + " ".join(argv)
    print(f"{args.name}: {get_study(args.name).budget(size).describe()}", flush=True)
    summary = run_study(args.name, size, args.out, command=command)
    print(json.dumps(summary["metrics"], indent=1, default=str)[:4000])
    print(f"{args.name}: {summary['wall_seconds']:.0f} s; results in "
          f"{args.out or ('results/' + args.name if args.full else '_build/experiments/' + args.name)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
