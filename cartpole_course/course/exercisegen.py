"""Write the student and solution notebooks from the exercise sources.

Each exercise source, ``exercises/<name>.md``, is a MyST markdown notebook
(jupytext) written once, with every solution between two markers inside a
function body::

    def kinetic_energy(...):
        # BEGIN SOLUTION "Exercise 2.1: write the pole's kinetic energy"
        ...solution lines...
        # END SOLUTION

``python -m cartpole_course.exercisegen exercises`` (``make exercises``) writes

* ``exercises/student/<name>.ipynb``: each block replaced by
  ``raise NotImplementedError("Exercise 2.1: ...")`` at the marker's
  indentation, a first cell saying how to work the notebook, no outputs;
* ``exercises/solutions/<name>.ipynb``: the markers removed, executed (kernel
  ``python3``, in its own folder) and stored with its outputs, so that nbval can
  compare a fresh run with them.

In the student notebook every check cell is read-only (``editable: false``,
``deletable: false``), and solution and check cells carry nbgrader's metadata
with a stable ``grade_id`` (``"lqr-riccati_step"``; see :func:`exercise_cells`),
which :mod:`cartpole_course.grade` uses to put the real checks back.

A notebook is rewritten only when its inputs changed (the source, and for the
solutions the package too). A student notebook that the student has edited is
copied to ``<name>-yours-<time>.ipynb`` before it is replaced; nothing here
deletes a student's work. ``--reset`` (``make reset-exercises``) moves the
edited notebooks and those copies to ``exercises/kept-<time>/`` and writes fresh
ones. Solutions run two at a time (``--jobs``, ``CARTPOLE_COURSE_JOBS``).

Malformed markers (no message, nesting, a BEGIN without END or the reverse, a
marker outside a function body) raise :class:`ExerciseSourceError`, which names
the file and the line.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import copy
import hashlib
import json
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import nbformat

from ..studies._study import ARITHMETIC_VARIABLES

__all__ = [
    "ExerciseSourceError", "SolutionBlock", "find_blocks", "make_student",
    "make_solution", "stub_messages", "solution_lines", "read_source",
    "execute_notebook", "execute_many", "default_jobs", "kernel_env", "generate", "is_edited",
    "reset_students", "handout", "HANDOUT_RESULTS", "ExerciseCell", "exercise_cells", "TOOL_MODULES", "main",
]

_MARKER = re.compile(r"^(?P<indent>[ \t]*)#\s*(?P<kind>BEGIN|END)\s+SOLUTION\b(?P<rest>.*)$",
                     re.IGNORECASE)
_MESSAGE = re.compile(r'^\s+"(?P<msg>[^"]*)"\s*$')
_PACKAGE = Path(__file__).resolve().parents[1]  # cartpole_course/ (this file is in course/)
_KIND_KEY = "cartpole_course"


class ExerciseSourceError(ValueError):
    """An exercise source is malformed; the message names the file and the line."""

    def __init__(self, where: str, line: int | None, problem: str):
        self.where, self.line, self.problem = where, line, problem
        place = f"{where}:{line}" if line is not None else where
        super().__init__(f"{place}: {problem}")


@dataclass(frozen=True)
class SolutionBlock:
    """One solution block of a code cell; lines are 0-based indices into the cell."""

    begin: int
    end: int
    indent: str
    message: str


def _check_in_functions(lines: list[str], blocks: list[SolutionBlock], fail) -> None:
    """Fail unless each block's stub would sit inside a function body."""
    out, stub_at = [], []
    pos = 0
    for b in blocks:
        out += lines[pos:b.begin]
        stub_at.append(len(out) + 1)  # 1-based line of the stub
        out.append(f"{b.indent}raise NotImplementedError")
        pos = b.end + 1
    out += lines[pos:]
    try:
        ast.parse("\n".join(lines))
    except SyntaxError:  # IPython magics, say: rely on the indentation check alone
        return
    try:
        tree = ast.parse("\n".join(out))
    except SyntaxError as exc:
        fail(blocks[0].begin, f"replacing the solution blocks by stubs gives invalid Python ({exc.msg}); "
                              "a block must hold whole statements of one function body")
    bodies = [(node.lineno, node.end_lineno) for node in ast.walk(tree)
              if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]
    for b, line in zip(blocks, stub_at):
        if not any(lo < line <= hi for lo, hi in bodies):
            fail(b.begin, "BEGIN SOLUTION outside a function body; put solution blocks "
                          "inside functions so that the student's stub raises when called")


def find_blocks(source: str, where: str = "<cell>", first_line: int | None = 1) -> list[SolutionBlock]:
    """Find and validate the solution blocks of one code cell.

    Parameters
    ----------
    source : str
        The cell's code.
    where : str
        Named in error messages (the source file).
    first_line : int or None
        Line number of the cell's first line in that file (None if unknown).
    """
    def fail(i, problem):
        line = None if first_line is None else first_line + i
        raise ExerciseSourceError(where, line, problem)

    lines = source.split("\n")
    blocks, open_at, open_indent, open_msg = [], None, "", ""
    for i, text in enumerate(lines):
        m = _MARKER.match(text)
        if m is None:
            if open_at is not None and text.strip() and not text.startswith(open_indent):
                fail(i, "a solution line is indented less than its BEGIN SOLUTION marker")
            continue
        kind, indent, rest = m["kind"].upper(), m["indent"], m["rest"]
        if kind == "BEGIN":
            if open_at is not None:
                fail(i, f"BEGIN SOLUTION inside another solution block (opened on line "
                        f"{'?' if first_line is None else first_line + open_at}); blocks cannot nest")
            msg = _MESSAGE.match(rest)
            if msg is None or not msg["msg"].strip():
                fail(i, 'BEGIN SOLUTION needs a message in double quotes, e.g. '
                        '# BEGIN SOLUTION "Exercise 2.1: write the kinetic energy"')
            if not indent:
                fail(i, "BEGIN SOLUTION outside a function body; put solution blocks "
                        "inside functions so that the student's stub raises when called")
            open_at, open_indent, open_msg = i, indent, msg["msg"].strip()
        else:
            if rest.strip():
                fail(i, "unexpected text after END SOLUTION")
            if open_at is None:
                fail(i, "END SOLUTION without a BEGIN SOLUTION before it")
            if indent != open_indent:
                fail(i, "END SOLUTION is not at the indentation of its BEGIN SOLUTION")
            if not any(t.strip() for t in lines[open_at + 1:i]):
                fail(open_at, "empty solution block")
            blocks.append(SolutionBlock(open_at, i, open_indent, open_msg))
            open_at = None
    if open_at is not None:
        fail(open_at, "BEGIN SOLUTION without an END SOLUTION in the same cell")
    if blocks:
        _check_in_functions(lines, blocks, fail)
    return blocks


def _cell_lines(nb, text: str | None) -> list[int | None]:
    """The file line of each cell's first source line, found in the raw text."""
    out, pos = [], 0
    for cell in nb.cells:
        idx = text.find(cell.source, pos) if (text and cell.source) else -1
        if idx < 0:
            out.append(None)
        else:
            out.append(text.count("\n", 0, idx) + 1)
            pos = idx + len(cell.source)
    return out


def _blocks_by_cell(nb, where: str, text: str | None = None):
    starts = _cell_lines(nb, text)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            place = where if starts[k] is not None else f"{where} (code cell {k})"
            yield k, find_blocks(cell.source, place, starts[k] if starts[k] is not None else 1)


@dataclass(frozen=True)
class ExerciseCell:
    """A cell of an exercise notebook that the grader knows: a solution or a check.

    ``index`` is the cell's position in the source; ``grade_id`` is stable
    (nbgrader's convention: the chapter and the checker's name, e.g.
    ``"lqr-riccati_step"``; a solution cell adds ``"-answer"``).
    """

    index: int
    role: str          # "solution" or "check"
    exercise: str      # "4.2"
    grade_id: str
    checker: str | None = None


_EXERCISE_NUMBER = re.compile(r"\bExercise\s+(\d+(?:\.\d+)*)")
_CHECKER_CALL = re.compile(r"\bchecks\.(\w+)\s*\(")


def _is_check(cell) -> bool:
    return cell.cell_type == "code" and "check" in cell.get("metadata", {}).get("tags", [])


def exercise_cells(nb, name: str, where: str = "<notebook>") -> list[ExerciseCell]:
    """The solution and check cells of an exercise source, with their exercise and grade id.

    A check cell belongs to the exercise of the k-th solution block when the
    notebook has as many exercises (distinct "Exercise N.M" messages) as check
    cells, and otherwise to the last exercise before it; ``exercise: "N.M"`` in
    the check cell's metadata overrides both. Its grade id names the checker it
    calls (``checks.riccati_step(...)``), or else the exercise.
    """
    blocks = list(_blocks_by_cell(nb, where))
    numbers, first_block = [], {}
    for k, bl in blocks:
        for b in bl:
            m = _EXERCISE_NUMBER.search(b.message)
            number = m[1] if m else b.message
            if number not in numbers:
                numbers.append(number)
                first_block[number] = k
    checks = [k for k, cell in enumerate(nb.cells) if _is_check(cell)]
    out, used = [], set()
    for i, k in enumerate(checks):
        cell = nb.cells[k]
        number = cell.metadata.get("exercise")
        if number is None:
            if len(checks) == len(numbers):
                number = numbers[i]
            else:
                before = [n for n in numbers if first_block[n] < k]
                number = before[-1] if before else f"check-{i + 1}"
        number = str(number)
        m = _CHECKER_CALL.search(cell.source)
        checker = m[1] if m else None
        gid = re.sub(r"[^A-Za-z0-9_-]", "_", f"{name}-{checker or 'exercise-' + number}")
        while gid in used:
            gid += "_"
        used.add(gid)
        out.append(ExerciseCell(k, "check", number, gid, checker))
    by_number = {c.exercise: c for c in out}
    for k, bl in blocks:
        if bl:
            m = _EXERCISE_NUMBER.search(bl[0].message)
            number = m[1] if m else bl[0].message
            check = by_number.get(number)
            gid = f"{check.grade_id}-answer" if check else re.sub(r"[^A-Za-z0-9_-]", "_", f"{name}-{number}-answer")
            out.append(ExerciseCell(k, "solution", number, gid, check.checker if check else None))
    return sorted(out, key=lambda c: c.index)


def _grading_metadata(cell, info: ExerciseCell) -> None:
    """nbgrader's cell metadata (schema 3), and a read-only check cell."""
    nbgrader = {"schema_version": 3, "grade_id": info.grade_id, "task": False}
    if info.role == "check":
        nbgrader.update(grade=True, solution=False, locked=True, points=1)
        cell.metadata["editable"] = False
        cell.metadata["deletable"] = False
    else:
        nbgrader.update(grade=False, solution=True, locked=False)
    cell.metadata["nbgrader"] = nbgrader
    cell.metadata[_KIND_KEY] = {"role": info.role, "exercise": info.exercise, "grade_id": info.grade_id}


def _rewrite(nb, replace, where: str, text: str | None, name: str | None = None):
    new = copy.deepcopy(nb)
    for k, blocks in _blocks_by_cell(nb, where, text):
        lines = nb.cells[k].source.split("\n")
        for b in reversed(blocks):
            lines[b.begin:b.end + 1] = replace(b, lines[b.begin + 1:b.end])
        new.cells[k].source = "\n".join(lines)
    name = name or Path(where).stem
    for info in exercise_cells(nb, name, where):
        _grading_metadata(new.cells[info.index], info)
    for i, cell in enumerate(new.cells):
        cell["id"] = f"cell-{i:03d}"
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    new.metadata.pop("jupytext", None)
    new.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    new.nbformat, new.nbformat_minor = 4, 5
    return new


def make_student(nb, where: str = "<notebook>", text: str | None = None, name: str | None = None):
    """The student version: each solution block becomes ``raise NotImplementedError(msg)``.

    Check cells are read-only (``editable``/``deletable`` false) and every
    solution and check cell carries nbgrader's metadata with a stable ``grade_id``.
    """
    return _rewrite(nb, lambda b, body: [f"{b.indent}raise NotImplementedError({json.dumps(b.message, ensure_ascii=False)})"],
                    where, text, name)


def make_solution(nb, where: str = "<notebook>", text: str | None = None, name: str | None = None):
    """The solution version: the markers removed, the solution lines kept."""
    return _rewrite(nb, lambda b, body: body, where, text, name)


def stub_messages(nb, where: str = "<notebook>") -> list[str]:
    """The message of every solution block, in order."""
    return [b.message for _, blocks in _blocks_by_cell(nb, where) for b in blocks]


def solution_lines(nb, where: str = "<notebook>") -> list[str]:
    """The stripped, non-blank lines inside solution blocks."""
    out = []
    for k, blocks in _blocks_by_cell(nb, where):
        lines = nb.cells[k].source.split("\n")
        out += [t.strip() for b in blocks for t in lines[b.begin + 1:b.end] if t.strip()]
    return out


def read_source(path) -> tuple[nbformat.NotebookNode, str]:
    """Read an exercise source (MyST markdown notebook): (notebook, raw text)."""
    import jupytext

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    return jupytext.reads(text, fmt="md:myst"), text


#: What ipykernel logs at every start on TCP; harmless here (the kernel listens on 127.0.0.1 only).
TCP_WARNING = "Kernel is running over TCP without encryption"


@contextlib.contextmanager
def quiet_kernel_stderr():
    """A file for a kernel's stderr (``client.execute(stderr=f)``): afterwards its lines are
    printed to our stderr, all but ipykernel's :data:`TCP_WARNING`."""
    with tempfile.TemporaryFile() as f:
        try:
            yield f
        finally:
            f.seek(0)
            text = f.read().decode("utf-8", "replace")
            kept = [line for line in text.splitlines(keepends=True) if TCP_WARNING not in line]
            if kept:
                sys.stderr.write("".join(kept))


def execute_notebook(nb, cwd, timeout: int = 600):
    """Run every cell (kernel ``python3``, working directory ``cwd``); raise on an error.

    The check cells run with the course's own answers blocked
    (:mod:`cartpole_course.checks._block`), as when grading.
    """
    from nbclient import NotebookClient

    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(cwd)}})
    with quiet_kernel_stderr() as stderr:
        client.execute(env={**kernel_env(), "CARTPOLE_COURSE_BLOCK_REFERENCES": "1"}, stderr=stderr)
    return nb


def _execute_job(job):
    """Worker of :func:`execute_many`: (notebook JSON, cwd) -> (executed JSON or None, error, seconds)."""
    text, cwd = job
    nb = nbformat.reads(text, as_version=4)
    t0 = time.perf_counter()
    try:
        execute_notebook(nb, cwd)
    except Exception as exc:  # CellExecutionError, DeadKernelError, timeout
        return None, str(exc), time.perf_counter() - t0
    return nbformat.writes(nb), None, time.perf_counter() - t0


def default_jobs() -> int:
    """How many notebooks to run at once: ``CARTPOLE_COURSE_JOBS``, else min(2, number of cores)."""
    try:
        return max(1, int(os.environ["CARTPOLE_COURSE_JOBS"]))
    except (KeyError, ValueError):
        return max(1, min(2, os.cpu_count() or 1))


def execute_many(notebooks: list, cwds: list, jobs: int | None = None):
    """Run several notebooks, ``jobs`` at a time, each in its own kernel.

    Returns a list of ``(notebook or None, error message or None, seconds)``, in order.
    """
    jobs = default_jobs() if jobs is None else max(1, jobs)
    work = [(nbformat.writes(nb), str(cwd)) for nb, cwd in zip(notebooks, cwds)]
    if jobs == 1 or len(work) == 1:
        results = [_execute_job(w) for w in work]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(jobs, len(work))) as pool:
            results = list(pool.map(_execute_job, work))
    return [(None if text is None else nbformat.reads(text, as_version=4), err, secs) for text, err, secs in results]


def kernel_env() -> dict:
    """The environment for a kernel: ours without MPLBACKEND, so figures display inline
    as in Jupyter and in the book (tests set MPLBACKEND=Agg for themselves)."""
    return {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}


def _student_intro(name: str) -> str:
    return f"""# Exercises: `{name}` (student notebook)

**How to work this notebook.**

1. Run the cells from the top, in order (Shift+Enter).
2. Each exercise is a function whose body is still
   `raise NotImplementedError("Exercise N.M: ...")`. Replace that line with your code.
3. Run the check cell under it (it calls `checks.<name>(your_function)`). It prints
   `✓ Exercise N.M passed.`, or says what was expected, what your function gave, and a hint.
   Check cells are read-only: when your teacher grades the notebook, the real checks
   run whatever is in them, and your function may not call the course's own answer.
4. Stuck? The worked solutions are in `../solutions/{name}.ipynb`. Try first.

This notebook is generated from `exercises/{name}.md` by `make exercises`. When that
source changes, `make exercises` first copies your edited notebook to
`{name}-yours-<date>.ipynb` in this folder, so your work is never lost."""


def _solution_intro(name: str) -> str:
    return (f"# Exercises: `{name}` (worked solutions)\n\nGenerated from `exercises/{name}.md` "
            "by `make exercises`, and run with its outputs stored; do not edit this file, "
            "edit the source.")


def _arithmetic() -> str:
    """The kernel choice this process runs under: solutions run under another are run again."""
    return " ".join(f"{k}={os.environ.get(k, '')}" for k in ARITHMETIC_VARIABLES)


def _sha(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else str(p).encode())
        h.update(b"\0")
    return h.hexdigest()


def _content_sha(nb) -> str:
    return _sha(json.dumps([(c.cell_type, c.source) for c in nb.cells]))


#: Modules of the package that no chapter or solution runs: changing them re-runs nothing.
TOOL_MODULES = ("exectimes.py", "grade.py", "prebuild.py")


def _package_sha() -> str:
    files = sorted(p for p in _PACKAGE.rglob("*.py") if p.name not in TOOL_MODULES)
    return _sha(*(f"{p.relative_to(_PACKAGE)}\n{p.read_text(encoding='utf-8')}" for p in files))


def _stored(path: Path) -> dict:
    try:
        return nbformat.read(path, as_version=4).metadata.get(_KIND_KEY, {})
    except (OSError, ValueError, json.JSONDecodeError):
        return {}


def _write(nb, path: Path, meta: dict) -> None:
    nb.metadata[_KIND_KEY] = meta
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".ipynb.tmp")
    nbformat.write(nb, tmp)
    tmp.replace(path)


def is_edited(path) -> bool:
    """Whether a student notebook differs from what the generator wrote (or is not one it wrote)."""
    path = Path(path)
    try:
        nb = nbformat.read(path, as_version=4)
    except (OSError, ValueError, json.JSONDecodeError):
        return True
    stored = nb.metadata.get(_KIND_KEY, {}).get("content_sha256")
    return stored is None or stored != _content_sha(nb)


def generate(src_dir="exercises", *, execute: bool = True, force: bool = False, log=print,
             jobs: int | None = None, solutions: bool = True) -> list[Path]:
    """Write student and solution notebooks for every ``<src_dir>/*.md``; return the files written.

    A student notebook is replaced only when its source (or this generator)
    changed, and one that the student edited is first kept as
    ``<name>-yours-<time>.ipynb``. Solutions run ``jobs`` at a time; with
    ``solutions=False`` only the student notebooks are written (the book links them).
    """
    src_dir = Path(src_dir)
    sources = sorted(src_dir.glob("*.md"))
    generator = Path(__file__).read_bytes()
    package = _package_sha() if execute else ""
    # validate everything before writing anything
    parsed = {}
    for src in sources:
        nb, text = read_source(src)
        where = str(src)
        parsed[src] = (make_student(nb, where, text, src.stem), make_solution(nb, where, text, src.stem), text)
    written, to_run = [], []
    for src, (student, solution, text) in parsed.items():
        name = src.stem
        s_path, k_path = src_dir / "student" / f"{name}.ipynb", src_dir / "solutions" / f"{name}.ipynb"
        s_hash = _sha(text, generator)
        student.cells.insert(0, nbformat.v4.new_markdown_cell(_student_intro(name), id="how-to"))
        old = _stored(s_path)
        if force or old.get("source_sha256") != s_hash:
            if s_path.exists() and is_edited(s_path):
                backup = s_path.with_name(f"{name}-yours-{time.strftime('%Y%m%d-%H%M%S')}.ipynb")
                s_path.replace(backup)
                log(f"exercisegen: you had edited {s_path}; kept your version as {backup}")
            _write(student, s_path, {"kind": "student", "source": src.name, "source_sha256": s_hash,
                                     "content_sha256": _content_sha(student)})
            written.append(s_path)
            log(f"exercisegen: wrote {s_path}")
        k_hash = _sha(text, generator, package, execute, _arithmetic())
        if solutions and (force or _stored(k_path).get("source_sha256") != k_hash):
            solution.cells.insert(0, nbformat.v4.new_markdown_cell(_solution_intro(name), id="about"))
            to_run.append((src, solution, k_path, {"kind": "solution", "source": src.name,
                                                   "source_sha256": k_hash, "executed": execute,
                                                   "arithmetic": {k: os.environ[k] for k in ARITHMETIC_VARIABLES
                                                                  if k in os.environ}}))
    if execute and to_run:
        for _, _, k_path, _ in to_run:
            k_path.parent.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        results = execute_many([nb for _, nb, _, _ in to_run], [k.parent for _, _, k, _ in to_run], jobs)
        failed = [(src, err) for (src, *_), (_, err, _) in zip(to_run, results) if err is not None]
        if failed:
            raise SystemExit("\n".join(f"exercisegen: the solution of {src} fails when run:\n{err}"
                                        for src, err in failed))
        for (src, *_), (_, _, secs) in zip(to_run, results):
            log(f"exercisegen: ran the solutions of {src} in {secs:.1f} s")
        log(f"exercisegen: {len(to_run)} solution notebook(s) in {time.perf_counter() - t0:.1f} s "
            f"({default_jobs() if jobs is None else jobs} at a time)")
        to_run = [(src, nb, k_path, meta) for (src, _, k_path, meta), (nb, _, _) in zip(to_run, results)]
    for src, solution, k_path, meta in to_run:
        _write(solution, k_path, meta)
        written.append(k_path)
        log(f"exercisegen: wrote {k_path}")
    if not written:
        log(f"exercisegen: {len(sources)} exercise notebook(s) up to date")
    return written


def reset_students(src_dir="exercises", *, log=print) -> Path | None:
    """Remove ``<src_dir>/student/`` after moving every edited notebook (and every
    ``-yours-`` backup) into ``<src_dir>/kept-<time>/``; return that folder (None if nothing was kept)."""
    student = Path(src_dir) / "student"
    if not student.is_dir():
        return None
    keep = [p for p in sorted(student.rglob("*")) if p.is_file()
            and not (p.suffix == ".ipynb" and p.parent == student and "-yours-" not in p.name and not is_edited(p))]
    kept = None
    if keep:
        kept = Path(src_dir) / f"kept-{time.strftime('%Y%m%d-%H%M%S')}"
        for p in keep:
            target = kept / p.relative_to(student)
            target.parent.mkdir(parents=True, exist_ok=True)
            p.replace(target)
        log(f"exercisegen: moved {len(keep)} edited notebook(s) and file(s) to {kept}")
    import shutil

    shutil.rmtree(student)
    log(f"exercisegen: removed {student}")
    return kept


_HANDOUT_README = """# Cart-pole exercises

The exercise notebooks of the course *Cart-Pole: from LQR to reinforcement
learning*, and the course's package `cartpole_course`, which the check cells use.

    python3 -m venv .venv
    .venv/bin/pip install -r requirements.txt
    .venv/bin/pip install --no-deps -e .
    .venv/bin/jupyter lab student/

Open a notebook in `student/`, replace each `raise NotImplementedError(...)` by your
code and run the check cell under it. Hand the notebooks back as they are.

`results/` holds the few stored runs that some exercises and checks read (the
LQR tree of the LQR-trees chapter, two SARSA studies); leave it next to
`cartpole_course/`.
"""

#: The stored studies that the exercises and their checkers read (``load_results``), each with the
#: files of it that they read. ``make handout`` copies these, and each study's ``summary.json``, into
#: ``<handout>/results/``; nothing else of ``results/``. tests/test_handout.py fails when an exercise
#: or a checker reads a study or a file that is not listed here.
HANDOUT_RESULTS = {
    "lqr_trees": ("tree.npz",),                    # exercise 7.4, checks.predict_tree
    "sarsa_mountain_car": ("mountain_car.npz",),   # exercise 9.4, checks.read_cost_to_go
    "sarsa_report004": ("report004.npz",),         # exercise 9.5, checks.diagnose_report004
    "sarsa_cap": ("cap.npz",),                     # exercise 9.6, checks.predict_cap
}


def _handout_results(results=None) -> list[tuple[Path, str]]:
    """The stored files of :data:`HANDOUT_RESULTS` in the results folder (``results``, else
    :func:`cartpole_course._results.results_root`), as ``(file, "study/name")``, after checking that each
    is there and, where its ``summary.json`` keeps digests, that it is what the study wrote."""
    from .._results import results_root

    root, out = results_root(results), []
    for study, files in HANDOUT_RESULTS.items():
        for name in ("summary.json", *files):
            src = root / study / name
            if not src.is_file():
                raise FileNotFoundError(f"the handout needs {src}, which is not there: run "
                                        f"`python -m cartpole_course.studies {study} --full`, or point "
                                        f"CARTPOLE_COURSE_RESULTS at a folder that holds {study}/{name}")
            out.append((src, f"{study}/{name}"))
        summary = json.loads((root / study / "summary.json").read_text(encoding="utf-8"))
        seal = summary.get("integrity", {}).get("files", {}) if isinstance(summary, dict) else {}
        for name in files:
            if name in seal and hashlib.sha256((root / study / name).read_bytes()).hexdigest() != seal[name]:
                raise ValueError(f"{root / study / name} is not the file that the study {study} wrote (its SHA-256 "
                                 "differs from the one in its summary.json); the handout would ship a changed "
                                 f"file: run `python -m cartpole_course.studies {study} --full` again")
    return out


def handout(src_dir="exercises", out="_build/handout", *, results=None, log=print) -> Path:
    """Write what a teacher gives students into ``out``: fresh student notebooks
    (never an edited local copy), the package, the stored studies that the exercises
    read (:data:`HANDOUT_RESULTS`, from ``results``, else the course's results folder),
    requirements and a README; no solutions."""
    import shutil

    src_dir, out = Path(src_dir), Path(out)
    stored = _handout_results(results)  # before anything is removed: a failed handout keeps the old one
    if out.exists():
        shutil.rmtree(out)
    (out / "student").mkdir(parents=True)
    generator = Path(__file__).read_bytes()
    for src in sorted(src_dir.glob("*.md")):
        nb, text = read_source(src)
        student = make_student(nb, str(src), text, src.stem)
        student.cells.insert(0, nbformat.v4.new_markdown_cell(_student_intro(src.stem), id="how-to"))
        _write(student, out / "student" / f"{src.stem}.ipynb",
               {"kind": "student", "source": src.name, "source_sha256": _sha(text, generator),
                "content_sha256": _content_sha(student)})
    root = _PACKAGE.parent
    shutil.copytree(_PACKAGE, out / "cartpole_course", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for src, rel in stored:
        (out / "results" / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, out / "results" / rel)
    for name in ("pyproject.toml", "requirements.txt"):
        if (root / name).exists():
            shutil.copy2(root / name, out / name)
    (out / "README.md").write_text(_HANDOUT_README, encoding="utf-8")
    archive = shutil.make_archive(str(out), "zip", root_dir=out.parent, base_dir=out.name)
    log(f"exercisegen: wrote the handout {out}/ and {archive}")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cartpole_course.exercisegen", description=__doc__.split("\n")[0])
    parser.add_argument("src_dir", nargs="?", default="exercises", help="folder of the exercise sources (*.md)")
    parser.add_argument("--no-execute", action="store_true", help="do not run the solution notebooks")
    parser.add_argument("--force", action="store_true", help="rewrite every notebook")
    parser.add_argument("--check", action="store_true", help="only validate the markers; write nothing")
    parser.add_argument("--jobs", type=int, default=None, help="solution notebooks to run at once (default 2)")
    parser.add_argument("--handout", metavar="DIR", default=None,
                        help="write the student notebooks, the package, the stored studies the exercises read "
                             "and a README into DIR (no solutions)")
    parser.add_argument("--students", action="store_true",
                        help="write only the student notebooks (the book's download links need them)")
    parser.add_argument("--reset", action="store_true",
                        help="move edited student notebooks to kept-<time>/, then write fresh ones")
    args = parser.parse_args(argv)
    try:
        if args.handout:
            try:
                handout(args.src_dir, args.handout)
            except (FileNotFoundError, ValueError) as exc:  # a stored study missing or changed, a bad source
                print(f"exercisegen: error: {exc}", file=sys.stderr)
                return 1
        elif args.reset:
            reset_students(args.src_dir)
            generate(args.src_dir, execute=not args.no_execute, jobs=args.jobs)
        elif args.check:
            for src in sorted(Path(args.src_dir).glob("*.md")):
                nb, text = read_source(src)
                make_student(nb, str(src), text)
                print(f"exercisegen: {src}: {len(stub_messages(nb, str(src)))} exercise(s), markers OK")
        elif args.students:
            generate(args.src_dir, execute=False, force=args.force, solutions=False)
        else:
            generate(args.src_dir, execute=not args.no_execute, force=args.force, jobs=args.jobs)
    except ExerciseSourceError as exc:
        print(f"exercisegen: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
