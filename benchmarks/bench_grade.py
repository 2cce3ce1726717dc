"""Speed of the grader on the generated class of tests/grade_fixtures.py.

Run with ``make bench`` (or ``.venv/bin/python benchmarks/bench_grade.py``).
Prints the wall time of grading the class (12 notebooks of chapter 2 "eom":
every broken kind, the all-correct and the untouched one) one and two at a
time, the seconds per notebook, and as the reference measured in the same run
the time of simply executing the solution notebook with nbclient (a kernel,
the imports, the checks). The ratio grade/plain is the grader's overhead per
notebook. Speeds are printed, never asserted anywhere.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from grade_fixtures import CHAPTER, SOURCES, make_class, versions  # noqa: E402

from cartpole_course import grade  # noqa: E402
from cartpole_course.exercisegen import execute_notebook  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        _, solution = versions(CHAPTER)
        t0 = time.perf_counter()
        execute_notebook(solution, tmp)
        plain = time.perf_counter() - t0
        folder = make_class(Path(tmp) / "class")
        print(f"plain nbclient run of the {CHAPTER} solution notebook: {plain:.1f} s")
        for jobs in (1, 2):
            t0 = time.perf_counter()
            rows, seconds = grade.grade(folder, src_dir=SOURCES, jobs=jobs, cell_timeout=30, notebook_timeout=300,
                                        log=lambda *a: None)
            wall = time.perf_counter() - t0
            per = sum(seconds) / len(seconds)
            print(f"grading {len(seconds)} notebooks, {jobs} at a time: {wall:.1f} s wall, {per:.1f} s per notebook "
                  f"(max {max(seconds):.1f} s; {per / plain:.2f} x the plain run)")
        print("(one notebook of the class sleeps in an endless loop into the 30 s cell limit)")


if __name__ == "__main__":
    main()
