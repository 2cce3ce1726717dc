"""nbgrader's own pipeline on one chapter's exercises: a course that runs on nbgrader can use ours as they are.

The exercise notebooks carry nbgrader's cell metadata (``grade_id``, ``points``,
locked check cells, solution cells). Here nbgrader 0.9.6 itself, in a fresh
course directory: ``nbgrader validate`` passes the solution notebook;
``generate_assignment`` makes the student version; ``autograde`` gives the
solution every point and the untouched student version none. The checks run
with the course's answers blocked, as in our own grader.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from book_support import ROOT, missing

pytestmark = pytest.mark.slow

CHAPTER = "lqr"


def _nbgrader(course: Path, *args) -> subprocess.CompletedProcess:
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}  # nbgrader calls `alembic`
    env.pop("MPLBACKEND", None)
    proc = subprocess.run([str(bin_dir / "nbgrader"), *args], cwd=course, capture_output=True, text=True, env=env,
                          timeout=900)
    assert proc.returncode == 0, f"nbgrader {' '.join(args)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def test_nbgrader_generates_and_autogrades_a_chapter(tmp_path):
    pytest.importorskip("nbgrader")
    solution = ROOT / "exercises" / "solutions" / f"{CHAPTER}.ipynb"
    if not solution.exists():
        missing(f"no {solution.relative_to(ROOT)}: run `make exercises` first")
    course = tmp_path / "course"
    (course / "source" / CHAPTER).mkdir(parents=True)
    shutil.copy(solution, course / "source" / CHAPTER / f"{CHAPTER}.ipynb")
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\n"
        f"c.CourseDirectory.root = {str(course)!r}\n"
        "c.CourseDirectory.course_id = 'cartpole'\n"
        f"c.CourseDirectory.db_assignments = [dict(name={CHAPTER!r})]\n"
        "c.CourseDirectory.db_students = [dict(id='solution'), dict(id='untouched')]\n"
        "c.ExecutePreprocessor.timeout = 600\n", encoding="utf-8")

    out = _nbgrader(course, "validate", str(course / "source" / CHAPTER / f"{CHAPTER}.ipynb"))
    assert "Success" in out.stdout + out.stderr, out.stdout[-2000:]

    _nbgrader(course, "generate_assignment", CHAPTER, "--force")
    released = course / "release" / CHAPTER / f"{CHAPTER}.ipynb"
    assert released.exists()
    for student, notebook in (("solution", solution), ("untouched", released)):
        target = course / "submitted" / student / CHAPTER
        target.mkdir(parents=True)
        shutil.copy(notebook, target / f"{CHAPTER}.ipynb")
    _nbgrader(course, "autograde", CHAPTER, "--force")

    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        scores = {s: gb.find_submission(CHAPTER, s) for s in ("solution", "untouched")}
        got = {s: (sub.score, sub.max_score) for s, sub in scores.items()}
    max_score = got["solution"][1]
    assert max_score >= 3, got
    assert got == {"solution": (max_score, max_score), "untouched": (0.0, max_score)}
