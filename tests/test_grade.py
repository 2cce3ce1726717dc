"""The grader (cartpole_course/grade.py) on a generated class (tests/grade_fixtures.py).

Every kind of broken submission is graded as what it is and the others go on;
the all-correct one passes every exercise and the untouched one attempts none.
The student version of every chapter fails every check with its stub's message
(so no check is vacuous). The checks come from the source, whatever the
student did to theirs, and the course's own answer is blocked.
"""

from __future__ import annotations

import csv
import os
import time

import nbformat
import pytest
from grade_fixtures import CHAPTER, EXPECTED, exercises_of, SOURCES, UNGRADABLE, make_class, make_untouched, rows_by_student, versions

from cartpole_course import exercisegen as gen
from cartpole_course import grade

CHAPTERS = sorted(p.stem for p in SOURCES.glob("*.md"))
# under pytest-xdist the other worker runs notebooks too: one kernel at a time here
JOBS = 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
slow = [pytest.mark.slow, pytest.mark.xdist_group("grading")]


# ------------------------------------------------------------ no kernel needed
def test_find_submissions(tmp_path):
    (tmp_path / "ann").mkdir()
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "ann" / "eom.ipynb")
    (tmp_path / "ann" / ".ipynb_checkpoints").mkdir()
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "ann" / ".ipynb_checkpoints" / "eom-checkpoint.ipynb")
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "ben.ipynb")
    (tmp_path / "cy").mkdir()
    (tmp_path / "gradebook.csv").write_text("old")
    (tmp_path / "notes.txt").write_text("not a notebook")
    found = [(s, p.name if p else None) for s, p, _ in grade.find_submissions(tmp_path)]
    assert found == [("ann", "eom.ipynb"), ("ben", "ben.ipynb"), ("cy", None)]


def test_identify_by_metadata_grade_ids_and_name():
    sources = grade.load_sources(SOURCES)
    student, _ = versions("lqr")
    from pathlib import Path

    assert grade.identify(student, Path("whatever.ipynb"), sources) == "lqr"
    student.metadata.pop("cartpole_course")
    assert grade.identify(student, Path("whatever.ipynb"), sources) == "lqr"  # by its grade ids
    assert grade.identify(None, Path("rl-yours-20260101.ipynb"), sources) == "rl"
    assert grade.identify(None, Path("ann_swingup.ipynb"), sources) == "swingup"
    assert grade.identify(nbformat.v4.new_notebook(), Path("notes.ipynb"), sources) is None


def test_the_source_checks_replace_the_students():
    sources = grade.load_sources(SOURCES)
    student, _ = versions(CHAPTER)
    check_21 = next(c for c in student.cells if c.metadata.get("cartpole_course", {}).get("exercise") == "2.1"
                    and c.metadata["cartpole_course"]["role"] == "check")
    check_21.source = "print('✓ Exercise 2.1 passed.')"  # edited
    student.cells.remove(next(c for c in student.cells if c.metadata.get("cartpole_course", {}) ==
                              {"role": "check", "exercise": "2.2", "grade_id": f"{CHAPTER}-pole_kinetic_energy"}))
    nb, plan, origin = grade.grading_notebook(student, sources[CHAPTER])
    assert [c["exercise"] for _, c in sorted(plan.items())] == exercises_of(CHAPTER)
    assert exercises_of(CHAPTER)[:4] == ["2.1", "2.2", "2.3", "2.4"]
    code = "\n".join(c.source for c in nb.cells)
    assert "print('✓ Exercise 2.1 passed.')" not in code
    assert "checks.euler_step(euler_step)" in code and "checks.pole_kinetic_energy(pole_kinetic_energy)" in code
    # the deleted check comes back right after the student's answer to 2.2
    answer = next(i for i, n in origin.items()
                  if student.cells[n - 1].metadata.get("nbgrader", {}).get("grade_id", "").endswith("energy-answer"))
    assert plan[answer + 1]["exercise"] == "2.2"


def test_student_check_cells_are_read_only_with_nbgrader_ids():
    student, _ = versions(CHAPTER)
    checks = [c for c in student.cells if "check" in c.metadata.get("tags", [])]
    assert checks and all(c.metadata["editable"] is False and c.metadata["deletable"] is False for c in checks)
    ids = [c.metadata["nbgrader"]["grade_id"] for c in student.cells if "nbgrader" in c.metadata]
    assert len(ids) == len(set(ids)) == 2 * len(checks)
    assert all(c.metadata["nbgrader"]["grade"] and c.metadata["nbgrader"]["locked"] for c in checks)


# ------------------------------------------------------------ the fixture class
# Session scope, not module: pytest-xdist may hand a worker this module's tests
# between other modules' tests, and a module fixture is then set up again (the
# grading ran twice per run that way).
@pytest.fixture(scope="session")
def graded(tmp_path_factory):
    folder = make_class(tmp_path_factory.mktemp("class"))
    t0 = time.perf_counter()
    # two at a time even under xdist: one of the class sleeps out the 30 s cell limit, and the other
    # notebooks run beside it meanwhile
    rows, seconds = grade.grade(folder, src_dir=SOURCES, jobs=2, cell_timeout=30, notebook_timeout=300,
                                log=lambda *a: None)
    wall = time.perf_counter() - t0
    print(f"\ngraded the fixture class ({len(seconds)} notebooks, 2 at a time) in {wall:.1f} s: "
          f"{sum(seconds) / len(seconds):.1f} s per notebook")
    return folder, rows, seconds


@pytest.mark.parametrize("student", sorted(EXPECTED))
@pytest.mark.slow
@pytest.mark.xdist_group("grading")
def test_each_submission_is_graded_as_what_it_is(graded, student):
    _, rows, _ = graded
    mine = rows_by_student(rows)[student]
    got = {r.exercise: (r.status, r.message) for r in mine}
    assert set(got) == set(EXPECTED[student]), got
    for ex, (status, fragment) in EXPECTED[student].items():
        assert got[ex][0] == status, f"{student} {ex}: {got[ex]}"
        assert fragment in got[ex][1], f"{student} {ex}: {fragment!r} not in {got[ex][1]!r}"
        if status == "passed":
            assert got[ex][1] == ""


@pytest.mark.parametrize("student", sorted(UNGRADABLE))
@pytest.mark.slow
@pytest.mark.xdist_group("grading")
def test_an_ungradable_submission_is_one_error(graded, student):
    _, rows, _ = graded
    mine = rows_by_student(rows)[student]
    assert len(mine) == 1 and mine[0].status == "error" and mine[0].exercise == ""
    assert UNGRADABLE[student] in mine[0].message


@pytest.mark.slow
@pytest.mark.xdist_group("grading")
def test_every_student_is_in_the_gradebook(graded):
    _, rows, _ = graded
    assert set(rows_by_student(rows)) == set(EXPECTED) | set(UNGRADABLE)
    assert {r.status for r in rows} == set(grade.STATUSES)


@pytest.mark.slow
@pytest.mark.xdist_group("grading")
def test_gradebook_and_summary(graded, tmp_path):
    folder, rows, seconds = graded
    grade.write_gradebook(rows, tmp_path / "gradebook.csv")
    grade.write_summary(rows, tmp_path / "summary.md", seconds)
    with open(tmp_path / "gradebook.csv", newline="", encoding="utf-8") as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == ["student", "notebook", "exercise", "status", "message"]
    assert len(table) == len(rows)
    assert {"student": "kernel_dies", "notebook": "kernel_dies.ipynb", "exercise": "2.1", "status": "passed",
            "message": ""} in table
    assert any(r["notebook"] == "all_correct/eom.ipynb" or r["notebook"] == "eom.ipynb" for r in table
               if r["student"] == "all_correct")
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    passed_21 = sum(1 for r in rows if r.exercise == "2.1" and r.status == "passed")
    line = next(t for t in summary.splitlines() if t.startswith("| 2.1 |"))
    assert line.split("|")[3].strip() == str(passed_21)
    assert "write this yourself" in next(t for t in summary.splitlines() if t.startswith("| 2.3 |"))
    assert "per notebook" in summary


@pytest.mark.slow
@pytest.mark.xdist_group("grading")
def test_cli_writes_into_the_folder_and_skips_its_own_output(tmp_path):
    folder = tmp_path / "subs"
    student, solution = versions(CHAPTER)
    nbformat.write(student, folder.mkdir() or folder / "zoe.ipynb")
    (folder / "gradebook.csv").write_text("an old gradebook\n")
    assert grade.main([str(folder), "--jobs", "1", "--exercises", str(SOURCES)]) == 0
    table = list(csv.DictReader(open(folder / "gradebook.csv", encoding="utf-8")))
    assert [(r["student"], r["status"]) for r in table] == [("zoe", "not attempted")] * len(exercises_of(CHAPTER))
    assert (folder / "summary.md").exists()
    assert grade.main([str(tmp_path / "missing")]) == 2


# ------------------------------------------------ every chapter, student version
@pytest.fixture(scope="session")
def untouched(tmp_path_factory):
    folder = make_untouched(tmp_path_factory.mktemp("untouched"), CHAPTERS)
    rows, _ = grade.grade(folder, src_dir=SOURCES, jobs=JOBS, cell_timeout=300, notebook_timeout=900,
                          log=lambda *a: None)
    return rows


@pytest.mark.parametrize("chapter", CHAPTERS)
@pytest.mark.slow
@pytest.mark.xdist_group("grading-stubs")  # its own fixture: the two graded folders may build on different workers
def test_student_version_fails_every_check_with_its_stub(untouched, chapter):
    nb, _ = gen.read_source(SOURCES / f"{chapter}.md")
    messages = gen.stub_messages(nb)
    mine = [r for r in untouched if r.notebook == f"{chapter}.ipynb"]
    assert len(mine) == len([c for c in gen.exercise_cells(nb, chapter) if c.role == "check"])
    seen = set()
    for r in mine:
        assert r.status == "not attempted", f"{chapter} {r.exercise}: {r.status}: {r.message}"
        hit = [m for m in messages if m in r.message]
        assert hit, f"{chapter} {r.exercise} did not fail with a stub message: {r.message}"
        seen.update(hit)
    assert seen == set(messages), f"{chapter}: no check fails with {sorted(set(messages) - seen)}"


def test_a_graded_kernel_loads_only_its_chapters_checkers():
    import subprocess
    import sys

    names = grade.checker_names(c["source"] for c in grade.load_sources(SOURCES)["eom"]["checks"])
    assert "pole_kinetic_energy" in names and all(not n.startswith("_") for n in names)
    code = ("import sys, cartpole_course.grade as g\n"
            f"g.kernel_setup({names!r})\n"
            "print(sorted(m.rsplit('.', 1)[1] for m in sys.modules if m.startswith('cartpole_course.course.checks.')"
            " and not m.rsplit('.', 1)[1].startswith('_')))\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "['eom']", out
    assert out[1] == "False"  # the eom checkers need no torch
    with pytest.raises(TypeError, match="sources must be"):
        grade.checker_names([b"checks.euler_step(f)"])
    with pytest.raises(TypeError, match="names must be"):
        grade.kernel_setup("euler_step")
