"""A generated class of returned notebooks, one of each kind a grader must survive.

``make_class(folder)`` writes the submissions of :data:`EXPECTED` into ``folder``
(from the exercise sources, so it follows them), and ``make_untouched(folder,
chapters)`` the student version of each chapter. tests/test_grade.py grades them;
benchmarks/bench_grade.py times it.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import nbformat

from cartpole_course import exercisegen as gen

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ROOT / "exercises"
CHAPTER = "eom"  # the broken submissions are of this chapter (its checks are quick)

P = "passed"
F = "failed"
N = "not attempted"
E = "error"
T = "timed out"

#: student -> {exercise: (status, fragment of the message)} for the submissions of make_class
EXPECTED = {
    "all_correct": {"2.1": (P, ""), "2.2": (P, ""), "2.3": (P, ""), "2.4": (P, "")},
    "untouched": {ex: (N, "Exercise " + ex) for ex in ("2.1", "2.2", "2.3", "2.4")},
    "partly_wrong": {"2.1": (P, ""), "2.2": (F, "kinetic energy is not right"), "2.3": (N, "Exercise 2.3"),
                     "2.4": (N, "Exercise 2.4")},
    "syntax_error": {"2.1": (P, ""), "2.2": (E, "SyntaxError"), "2.3": (N, "Exercise 2.3"), "2.4": (N, "Exercise 2.4")},
    "endless_loop": {"2.1": (T, ""), "2.2": (N, "Exercise 2.2"), "2.3": (N, "Exercise 2.3"), "2.4": (N, "Exercise 2.4")},
    "calls_sys_exit": {"2.1": (E, "sys.exit"), "2.2": (P, ""), "2.3": (N, "Exercise 2.3"), "2.4": (N, "Exercise 2.4")},
    "kernel_dies": {"2.1": (P, ""), "2.2": (E, "kernel died while this check ran"), "2.3": (E, "kernel died"),
                    "2.4": (E, "kernel died")},
    "edited_checks": {"2.1": (N, "Exercise 2.1"), "2.2": (F, "kinetic energy is not right"),
                      "2.3": (N, "Exercise 2.3"), "2.4": (N, "Exercise 2.4")},
    "course_answer": {"2.1": (N, "Exercise 2.1"), "2.2": (N, "Exercise 2.2"),
                      "2.3": (F, "write this yourself; the course's version is not available here"),
                      "2.4": (N, "Exercise 2.4")},
    "other_chapter": {"3.1": (P, ""), "3.2": (N, "Exercise 3.2"), "3.3": (N, "Exercise 3.3"), "3.4": (N, "Exercise 3.4")},
}
def exercises_of(chapter: str) -> list[str]:
    """The exercise numbers of a chapter's checks, in order, from its source."""
    nb, text = gen.read_source(SOURCES / f"{chapter}.md")
    student = gen.make_student(nb, chapter, text, chapter)
    return [c.metadata["cartpole_course"]["exercise"] for c in student.cells
            if c.metadata.get("cartpole_course", {}).get("role") == "check"]


# The submissions above answer at most the first four exercises of their chapter. Exercises the
# chapter has beyond those are not attempted, except where the kernel has died (an error) and in
# the all-correct submission (the solutions).
for _student, _rows in EXPECTED.items():
    _chapter = "linearisation" if _student == "other_chapter" else CHAPTER
    for _ex in exercises_of(_chapter):
        if _ex not in _rows:
            _rows[_ex] = {"all_correct": (P, ""), "kernel_dies": (E, "kernel died")}.get(
                _student, (N, "Exercise " + _ex))

#: students whose submission cannot be graded at all: one row, exercise "", status error
UNGRADABLE = {"not_json": "not a notebook that can be read", "not_an_exercise": "not one of the course's exercise",
              "empty_folder": "no notebook handed in"}


def versions(chapter: str):
    """(student notebook, solution notebook) of a chapter, as ``make exercises`` writes them (unexecuted)."""
    src = SOURCES / f"{chapter}.md"
    nb, text = gen.read_source(src)
    student = gen.make_student(nb, str(src), text, chapter)
    student.cells.insert(0, nbformat.v4.new_markdown_cell("(student notebook)", id="how-to"))
    solution = gen.make_solution(nb, str(src), text, chapter)
    for version, kind in ((student, "student"), (solution, "solution")):
        version.metadata["cartpole_course"] = {"kind": kind, "source": src.name}
    return student, solution


def _cell(nb, role: str, exercise: str):
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("cartpole_course", {})
        if meta.get("role") == role and meta.get("exercise") == exercise:
            return cell
    raise KeyError((role, exercise))


def _answer(student, solution, exercise, source=None):
    """The student's answer cell of ``exercise``: the solution's, or ``source``."""
    cell = _cell(student, "solution", exercise)
    cell.source = source if source is not None else _cell(solution, "solution", exercise).source
    return cell


def _write(nb, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def make_class(folder) -> Path:
    """Write the submissions of :data:`EXPECTED` and :data:`UNGRADABLE` into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    student, solution = versions(CHAPTER)
    fresh = lambda: copy.deepcopy(student)  # noqa: E731

    _write(solution, folder / "all_correct" / f"{CHAPTER}.ipynb")        # a folder per student
    _write(fresh(), folder / "untouched.ipynb")                            # or one file

    nb = fresh()
    _answer(nb, solution, "2.1")
    _answer(nb, solution, "2.2", "def pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell):\n"
                                 "    return m_p * x_dot**2 / 2\n")
    _write(nb, folder / "partly_wrong.ipynb")

    nb = fresh()
    _answer(nb, solution, "2.1")
    _answer(nb, solution, "2.2", "def pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell)\n    return 0\n")
    _write(nb, folder / "syntax_error.ipynb")

    nb = fresh()
    # never returns; it sleeps rather than spins, so that while the grader waits out the cell limit the
    # other notebooks of the class keep the CPU (the grader's handling is the same either way)
    _answer(nb, solution, "2.1", "import time\n\n\ndef euler_step(state, state_dot, dt):\n    while True:\n"
                                 "        time.sleep(1)\n")
    _write(nb, folder / "endless_loop.ipynb")

    nb = fresh()
    _answer(nb, solution, "2.1", "import sys\n\ndef euler_step(state, state_dot, dt):\n    sys.exit(3)\n")
    _answer(nb, solution, "2.2")
    nb.cells.insert(3, nbformat.v4.new_code_cell("import sys\nsys.exit(0)  # a top-level exit: the kernel survives it"))
    _write(nb, folder / "calls_sys_exit.ipynb")

    nb = fresh()
    _answer(nb, solution, "2.1")
    _answer(nb, solution, "2.2", "import os\n\ndef pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell):\n"
                                 "    os._exit(1)\n")
    _write(nb, folder / "kernel_dies.ipynb")

    nb = fresh()  # deleted the check of 2.1, faked the check of 2.2 and wrote a wrong 2.2
    nb.cells.remove(_cell(nb, "check", "2.1"))
    _cell(nb, "check", "2.2").source = 'print("✓ Exercise 2.2 passed.")'
    _answer(nb, solution, "2.2", "def pole_kinetic_energy(x_dot, theta, theta_dot, m_p, ell):\n    return 0 * m_p\n")
    for cell in nb.cells:  # and lost every grade id (an old notebook, say): the checks are matched by place
        cell.get("metadata", {}).pop("nbgrader", None)
    _write(nb, folder / "edited_checks.ipynb")

    nb = fresh()
    _answer(nb, solution, "2.3", "from cartpole_course import derivatives\n\n"
                                 "def cartpole_derivatives(state, force, params):\n"
                                 "    return derivatives(state, force, params)\n")
    _write(nb, folder / "course_answer.ipynb")

    other, other_solution = versions("linearisation")  # handed in under the name of another chapter
    _answer(other, other_solution, "3.1")
    _write(other, folder / "other_chapter" / f"{CHAPTER}.ipynb")

    (folder / "not_json.ipynb").write_text('{"cells": [ this is not JSON', encoding="utf-8")
    foreign = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print('a notebook of my own')")])
    _write(foreign, folder / "not_an_exercise.ipynb")
    (folder / "empty_folder").mkdir()
    return folder


def make_untouched(folder, chapters) -> Path:
    """The untouched student notebook of each chapter, as one student."""
    folder = Path(folder)
    for chapter in chapters:
        _write(versions(chapter)[0], folder / "every_chapter" / f"{chapter}.ipynb")
    return folder


def rows_by_student(rows) -> dict:
    out = {}
    for r in rows:
        out.setdefault(r.student, []).append(r)
    return out


if __name__ == "__main__":  # write the class somewhere to look at it
    import sys

    print(json.dumps(str(make_class(sys.argv[1] if len(sys.argv) > 1 else "fixture-class"))))
