"""A student's work is never lost: make clean, make exercises, make book, make test,
a change of the exercise source and make reset-exercises all keep it.

The Makefile targets run for real in a copy of the project's skeleton (the
Makefile and a small exercise source), against this checkout's .venv (`make -o`
keeps make from ever rebuilding it). `make book` and `make test` are checked by
what they would run (`make -n`): nothing but the generator touches
exercises/student/, and the generator's own keeping is tested here.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import nbformat
import pytest
import yaml

from cartpole_course import exercisegen as gen

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = Path(__file__).resolve().parent / "data" / "example_exercise.md"
VENV = ROOT / ".venv"
needs_venv = pytest.mark.skipif(not (VENV / ".installed").exists() or not shutil.which("make"),
                                reason="needs make and this checkout's .venv (make venv)")


def make(tmp, *targets, dry=False):
    cmd = ["make", "-C", str(tmp), f"VENV={VENV}", "-o", str(VENV / ".installed")] + (["-n"] if dry else [])
    proc = subprocess.run(cmd + list(targets), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"make {' '.join(targets)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture
def project(tmp_path):
    """The Makefile, an exercise source, and a student notebook the student has edited."""
    for name in ("Makefile", "requirements.txt", "pyproject.toml", "_config.yml", "_toc.yml"):
        shutil.copy2(ROOT / name, tmp_path / name)  # copy2 keeps the times: .venv stays up to date
    (tmp_path / "exercises").mkdir()
    shutil.copy2(EXAMPLE, tmp_path / "exercises" / "example.md")
    gen.generate(tmp_path / "exercises", execute=False, log=lambda *a: None)
    student = tmp_path / "exercises" / "student" / "example.ipynb"
    nb = nbformat.read(student, as_version=4)
    cell = next(c for c in nb.cells if "raise NotImplementedError(\"Exercise 9.1" in c.source)
    cell.source = cell.source.replace('raise NotImplementedError("Exercise 9.1: write the kinetic energy")',
                                      "return 0.5 * mass * speed**2  # my answer")
    nbformat.write(nb, student)
    (tmp_path / "exercises" / "student" / "example-yours-20260101-000000.ipynb").write_text(
        student.read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "_build").mkdir()
    return tmp_path


def mine(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.ipynb") if "# my answer" in p.read_text(encoding="utf-8"))


def test_the_edit_is_an_edit(project):
    assert gen.is_edited(project / "exercises" / "student" / "example.ipynb")


@needs_venv
def test_make_clean_and_distclean_keep_student_work(project):
    make(project, "clean")
    assert not (project / "_build").exists()
    assert len(mine(project / "exercises" / "student")) == 2
    # distclean removes a virtual environment: give it a dummy one
    (project / "dummy-venv").mkdir()
    subprocess.run(["make", "-C", str(project), "VENV=dummy-venv", "distclean"], check=True, capture_output=True)
    assert not (project / "dummy-venv").exists()
    assert len(mine(project / "exercises" / "student")) == 2


@needs_venv
def test_make_exercises_keeps_the_edit_and_backs_it_up_when_the_source_changes(project):
    student = project / "exercises" / "student" / "example.ipynb"
    make(project, "exercises")  # the source did not change: nothing is rewritten
    assert "# my answer" in student.read_text(encoding="utf-8")
    src = project / "exercises" / "example.md"
    src.write_text(src.read_text(encoding="utf-8") + "\nOne more line.\n", encoding="utf-8")
    make(project, "exercises")
    kept = [p for p in mine(project / "exercises" / "student") if p.name != "example-yours-20260101-000000.ipynb"]
    assert len(kept) == 1 and kept[0].name.startswith("example-yours-")
    assert "# my answer" not in student.read_text(encoding="utf-8")  # a fresh notebook for the new source


@needs_venv
def test_make_reset_exercises_moves_edited_work_to_a_dated_folder(project):
    make(project, "reset-exercises")
    kept = [d for d in (project / "exercises").iterdir() if d.name.startswith("kept-")]
    assert len(kept) == 1 and re.fullmatch(r"kept-\d{8}-\d{6}", kept[0].name)
    assert sorted(p.name for p in mine(kept[0])) == ["example-yours-20260101-000000.ipynb", "example.ipynb"]
    assert not mine(project / "exercises" / "student")
    assert (project / "exercises" / "student" / "example.ipynb").exists()  # and fresh ones were written


@needs_venv
@pytest.mark.parametrize("target", ["book", "test", "exercises", "clean", "distclean", "lab", "handout"])
def test_no_other_target_touches_student_notebooks(target):
    """What `make -n` would run for the target, in this checkout: only the generator goes near them."""
    if not (ROOT / "book").exists():
        pytest.skip("no book/")
    out = subprocess.run(["make", "-C", str(ROOT), "-n", "-o", str(VENV / ".installed"), target],
                         capture_output=True, text=True, timeout=120).stdout
    for line in out.splitlines():
        words = line.replace(";", " ").split()
        removes = {"rm", "mv"} & set(words)
        touched = [w for w in words if w.strip("\"'").startswith("exercises")
                   and w.strip("\"'").rstrip("/") != "exercises/solutions"]
        if "exercises/student" in line or (removes and touched):
            pytest.fail(f"make {target} would run: {line}")


def test_the_book_build_does_not_read_or_write_the_exercises_folder():
    config = yaml.safe_load((ROOT / "_config.yml").read_text(encoding="utf-8"))
    assert "exercises" in config["exclude_patterns"]


def test_students_only_writes_the_student_notebooks_and_a_full_run_keeps_them(tmp_path):
    """`make book` writes the student notebooks first (its pages link them); `make exercises` then keeps them."""
    src = tmp_path / "ex"
    src.mkdir()
    shutil.copy(ROOT / "exercises" / "eom.md", src)
    student = src / "student" / "eom.ipynb"
    assert gen.main(["--students", str(src)]) == 0
    assert student.exists() and not (src / "solutions").exists()
    before = student.read_bytes()
    written = gen.generate(src, execute=False, log=lambda *a: None)
    assert student not in written and student.read_bytes() == before
    assert (src / "solutions" / "eom.ipynb") in written
