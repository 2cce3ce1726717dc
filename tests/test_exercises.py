"""The exercise system: the generator, and every real exercise notebook.

Unit tests (fast) run the generator on tests/data/example_exercise.md and on
small malformed sources. For each exercises/<name>.md the student version holds
no solution line, and (marked `book`, after `make exercises`) the solution
version passed every check when it ran. That the student version fails every
check with its stub's message is tests/test_grade.py's, through the grader.
"""

from __future__ import annotations

import ast
import json
import textwrap
from pathlib import Path

import nbformat
import pytest
from book_support import missing

from cartpole_course import exercisegen as gen
from cartpole_course.exercisegen import ExerciseSourceError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = Path(__file__).resolve().parent / "data" / "example_exercise.md"
EXERCISES = sorted((ROOT / "exercises").glob("*.md"))
HEADER = textwrap.dedent("""\
    ---
    jupytext:
      text_representation:
        extension: .md
        format_name: myst
    kernelspec:
      display_name: Python 3
      language: python
      name: python3
    ---

    # A malformed exercise

    """)


def code_cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def is_check(cell) -> bool:
    return "check" in cell.get("metadata", {}).get("tags", [])


def solution_only_lines(nb, text: str) -> set[str]:
    """Lines inside solution blocks that appear nowhere else in the source."""
    outside = set()
    for cell in code_cells(gen.make_student(nb)):
        outside.update(t.strip() for t in cell.source.split("\n"))
    return set(gen.solution_lines(nb)) - outside


def write_source(tmp_path, body: str, name="bad.md") -> Path:
    path = tmp_path / name
    path.write_text(HEADER + textwrap.dedent(body), encoding="utf-8")
    return path


def line_of(path: Path, needle: str) -> int:
    return next(i for i, t in enumerate(path.read_text().split("\n"), 1) if needle in t)


# --------------------------------------------------------------- the generator


@pytest.fixture(scope="session")
def example():
    return gen.read_source(EXAMPLE)


def test_stub_replaces_block_at_marker_indentation(example):
    nb, text = example
    student = gen.make_student(nb, str(EXAMPLE), text)
    code = "\n".join(c.source for c in code_cells(student))
    assert '\n    raise NotImplementedError("Exercise 9.1: write the kinetic energy")\n' in code
    assert '\n        raise NotImplementedError("Exercise 9.2: write the small-angle period")\n' in code
    assert "SOLUTION" not in code
    for line in ("energy = 0.5 * mass * speed**2", "return energy", "math.sqrt(length / gravity)"):
        assert line not in code
    # what surrounds a block is kept, and every cell is still valid Python
    assert 'raise ValueError("length must be positive")' in code
    assert '"""Kinetic energy (J) of a point mass (kg) moving at a speed (m/s)."""' in code
    for cell in code_cells(student):
        ast.parse(cell.source)


def test_solution_drops_only_the_markers(example):
    nb, text = example
    solution = gen.make_solution(nb, str(EXAMPLE), text)
    code = "\n".join(c.source for c in code_cells(solution))
    assert "SOLUTION" not in code and "NotImplementedError(\"Exercise" not in code
    assert "    energy = 0.5 * mass * speed**2\n    return energy\n" in code
    assert "        return 2 * math.pi * math.sqrt(length / gravity)\n" in code
    n_marker_lines = sum(line.strip().startswith("# BEGIN") or line.strip() == "# END SOLUTION"
                         for c in code_cells(nb) for line in c.source.split("\n"))
    assert sum(len(c.source.split("\n")) for c in code_cells(nb)) - n_marker_lines == \
        sum(len(c.source.split("\n")) for c in code_cells(solution))


def test_cells_tags_and_metadata_are_kept(example):
    nb, text = example
    for version in (gen.make_student(nb, text=text), gen.make_solution(nb, text=text)):
        assert [is_check(c) for c in code_cells(version)] == [is_check(c) for c in code_cells(nb)]
        assert version.metadata["kernelspec"]["name"] == "python3"
        assert "jupytext" not in version.metadata
        nbformat.validate(version)


def test_stub_messages_and_solution_lines(example):
    nb, _ = example
    assert gen.stub_messages(nb) == ["Exercise 9.1: write the kinetic energy",
                                     "Exercise 9.2: write the small-angle period"]
    assert gen.solution_lines(nb) == ["energy = 0.5 * mass * speed**2", "return energy",
                                      "return 2 * math.pi * math.sqrt(length / gravity)"]


def test_message_is_a_safe_python_string(tmp_path):
    path = write_source(tmp_path, '''\
        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION "Exercise 1.1: use \\\\n and 'quotes' — ✓"
            return 1
            # END SOLUTION
        ```
        ''')
    nb, text = gen.read_source(path)
    cell = code_cells(gen.make_student(nb, str(path), text))[0]
    ns = {}
    exec(cell.source, ns)
    with pytest.raises(NotImplementedError, match="Exercise 1.1: use .* 'quotes' — ✓"):
        ns["f"]()


BAD = {
    "no message": ('''\
        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION
            return 1
            # END SOLUTION
        ```
        ''', "# BEGIN SOLUTION", "needs a message in double quotes"),
    "empty message": ('''\
        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION ""
            return 1
            # END SOLUTION
        ```
        ''', "# BEGIN SOLUTION", "needs a message"),
    "nested": ('''\
        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION "Exercise 1.1: outer"
            x = 1
            # BEGIN SOLUTION "Exercise 1.2: inner"
            return x
            # END SOLUTION
            # END SOLUTION
        ```
        ''', "Exercise 1.2", "cannot nest"),
    "begin without end": ('''\
        Some prose.

        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION "Exercise 1.1: no end"
            return 1
        ```

        ```{code-cell} ipython3
        def g():
            return 2
            # END SOLUTION
        ```
        ''', "Exercise 1.1", "without an END SOLUTION"),
    "end without begin": ('''\
        ```{code-cell} ipython3
        def f():
            return 1
            # END SOLUTION
        ```
        ''', "# END SOLUTION", "without a BEGIN SOLUTION"),
    "at indentation 0": ('''\
        ```{code-cell} ipython3
        # BEGIN SOLUTION "Exercise 1.1: top level"
        x = 1
        # END SOLUTION
        ```
        ''', "Exercise 1.1", "outside a function body"),
    "indented but not in a function": ('''\
        ```{code-cell} ipython3
        if True:
            # BEGIN SOLUTION "Exercise 1.1: in an if"
            x = 1
            # END SOLUTION
        ```
        ''', "Exercise 1.1", "outside a function body"),
    "end at another indentation": ('''\
        ```{code-cell} ipython3
        def f():
            for i in range(3):
                # BEGIN SOLUTION "Exercise 1.1: loop"
                print(i)
            # END SOLUTION
        ```
        ''', "# END SOLUTION", "not at the indentation"),
    "empty block": ('''\
        ```{code-cell} ipython3
        def f():
            # BEGIN SOLUTION "Exercise 1.1: nothing"
            # END SOLUTION
            return 1
        ```
        ''', "Exercise 1.1", "empty solution block"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_malformed_markers_name_file_and_line(tmp_path, case):
    body, needle, problem = BAD[case]
    path = write_source(tmp_path, body)
    nb, text = gen.read_source(path)
    with pytest.raises(ExerciseSourceError, match=problem) as info:
        gen.make_student(nb, str(path), text)
    assert info.value.where == str(path)
    assert info.value.line == line_of(path, needle)
    assert str(info.value).startswith(f"{path}:{info.value.line}: ")


def test_cli_reports_errors_and_writes_nothing(tmp_path, capsys):
    write_source(tmp_path, BAD["nested"][0], name="broken.md")
    assert gen.main([str(tmp_path), "--no-execute"]) == 1
    assert "broken.md:" in capsys.readouterr().err
    assert not (tmp_path / "student").exists() and not (tmp_path / "solutions").exists()


def test_generate_writes_both_versions_and_is_idempotent(tmp_path):
    (tmp_path / "example.md").write_text(EXAMPLE.read_text(), encoding="utf-8")
    written = gen.generate(tmp_path, execute=False, log=lambda *a: None)
    student = tmp_path / "student" / "example.ipynb"
    solution = tmp_path / "solutions" / "example.ipynb"
    assert set(written) == {student, solution}
    nb = nbformat.read(student, as_version=4)
    assert nb.cells[0].cell_type == "markdown" and "How to work this notebook" in nb.cells[0].source
    assert all(c.outputs == [] and c.execution_count is None for c in code_cells(nb))
    assert "raise NotImplementedError(\"Exercise" not in "".join(c.source for c in code_cells(nbformat.read(solution, 4)))
    assert gen.generate(tmp_path, execute=False, log=lambda *a: None) == []
    assert gen.main([str(tmp_path), "--check"]) == 0


def test_edited_student_notebook_is_kept(tmp_path):
    src = tmp_path / "example.md"
    src.write_text(EXAMPLE.read_text(), encoding="utf-8")
    gen.generate(tmp_path, execute=False, log=lambda *a: None)
    student = tmp_path / "student" / "example.ipynb"
    nb = nbformat.read(student, as_version=4)
    nb.cells[4].source = nb.cells[4].source.replace("raise NotImplementedError", "return 42  #")
    nbformat.write(nb, student)
    assert gen.generate(tmp_path, execute=False, log=lambda *a: None) == []  # source unchanged: untouched
    src.write_text(EXAMPLE.read_text() + "\nOne more line.\n", encoding="utf-8")
    gen.generate(tmp_path, execute=False, log=lambda *a: None)
    backups = list((tmp_path / "student").glob("example-yours-*.ipynb"))
    assert len(backups) == 1 and "return 42" in backups[0].read_text()
    assert "return 42" not in student.read_text()


@pytest.mark.book
def test_generate_executes_solutions(tmp_path):
    (tmp_path / "example.md").write_text(EXAMPLE.read_text(), encoding="utf-8")
    gen.generate(tmp_path, execute=True, log=lambda *a: None)
    nb = nbformat.read(tmp_path / "solutions" / "example.ipynb", as_version=4)
    checks = [c for c in code_cells(nb) if is_check(c)]
    assert len(checks) == 2
    for cell in checks:
        assert any("passed" in o.get("text", "") for o in cell.outputs), cell.outputs


# ------------------------------------------------------ the real exercises


def _real(src: Path):
    nb, text = gen.read_source(src)
    return nb, text, gen.make_student(nb, str(src), text), gen.make_solution(nb, str(src), text)


needs_exercises = pytest.mark.skipif(not EXERCISES, reason="no exercises/*.md yet")
ids = [p.stem for p in EXERCISES]


@needs_exercises
@pytest.mark.parametrize("src", EXERCISES, ids=ids)
def test_student_notebook_holds_no_solution(src):
    nb, text, student, _ = _real(src)
    assert gen.stub_messages(nb), f"{src.name} has no solution block"
    secret = solution_only_lines(nb, text)
    versions = {"generated": student}
    on_disk = ROOT / "exercises" / "student" / f"{src.stem}.ipynb"
    if on_disk.exists() and not gen.is_edited(on_disk):  # a student's own work is theirs to fill in
        versions[str(on_disk.relative_to(ROOT))] = nbformat.read(on_disk, as_version=4)
    for label, version in versions.items():
        code = {t.strip() for c in code_cells(version) for t in c.source.split("\n")}
        leaked = sorted(secret & code)
        assert not leaked, f"{label} contains solution lines: {leaked}"
        assert not any(c.get("outputs") for c in code_cells(version)), f"{label} has outputs"


@needs_exercises
@pytest.mark.parametrize("src", EXERCISES, ids=ids)
def test_every_check_is_a_check(src):
    nb, _, _, _ = _real(src)
    checks = [c for c in code_cells(nb) if is_check(c)]
    assert checks, f"{src.name} has no cell tagged `check`"
    for cell in checks:
        assert "SOLUTION" not in cell.source, f"{src.name}: a check cell holds a solution block"


# The student version of every chapter fails every check with its stub's message:
# tests/test_grade.py grades them (test_student_version_fails_every_check_with_its_stub).


@pytest.mark.book
@needs_exercises
@pytest.mark.parametrize("src", EXERCISES, ids=ids)
def test_solution_version_passes_every_check(src):
    """`make exercises` ran the solutions (errors stop it) with the course's answers blocked; every
    check printed "passed". tests/test_notebooks.py runs them again and compares the outputs."""
    notebook = ROOT / "exercises" / "solutions" / f"{src.stem}.ipynb"
    if not notebook.exists():
        missing(f"no {notebook.relative_to(ROOT)}: run `make exercises` first")
    nb = nbformat.read(notebook, as_version=4)
    meta = nb.metadata.get("cartpole_course", {})
    assert meta.get("executed"), f"{notebook.name} was written without running it; run `make exercises`"
    _, _, _, solution = _real(src)
    assert meta.get("source_sha256") and [c.source for c in code_cells(nb)] == \
        [c.source for c in code_cells(solution)], f"{notebook.name} is older than {src.name}; run `make exercises`"
    checks = [c for c in code_cells(nb) if is_check(c)]
    assert len(checks) == len(gen.stub_messages(_real(src)[0]))
    for cell in checks:
        out = "".join(o.get("text", "") for o in cell.outputs if o.get("output_type") == "stream")
        assert "passed" in out, f"{src.name}: this check did not print 'passed':\n{cell.source}\n--- {out}"
