"""Grade a class's returned exercise notebooks.

``python -m cartpole_course.grade SUBMISSIONS/`` (``make grade DIR=SUBMISSIONS``)
takes a folder with one notebook or one folder of notebooks per student, runs
each notebook in a fresh kernel (nbclient) with a time limit per cell and per
notebook, and writes ``gradebook.csv`` (columns ``student, notebook, exercise,
status, message``) and ``summary.md`` into the folder, or into ``--out DIR``.

A status is one of :data:`STATUSES`. The checks are those of the exercise
*source* (``exercises/<chapter>.md``), not the student's copy: the student's
check cells are dropped and the real ones put in their place (found by their
nbgrader ``grade_id``), so a deleted or edited check still runs. While a check
runs, the package's own answer to its exercise is blocked
(:mod:`cartpole_course.checks._block`). A broken notebook (a syntax error, an
endless loop, ``sys.exit``, a dying kernel, a file that is not a notebook, a
notebook of no exercise) is graded as errors or time-outs, and the others go
on.

Grading runs the students' code with your permissions; a kernel with time
limits is not a sandbox. README.md ("For teachers") shows how to run it in a
container or under an account of its own.
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["STATUSES", "Row", "find_submissions", "load_sources", "identify", "grading_notebook",
           "grade_notebook", "grade", "write_gradebook", "write_summary", "kernel_setup", "checker_names",
           "run_check", "main"]

STATUSES = ("passed", "failed", "not attempted", "error", "timed out")
MIME = "application/vnd.cartpole-course.grade+json"
OUTPUTS = ("gradebook.csv", "summary.md")
_GRADER = "__cartpole_course_grade__"


@dataclass
class Row:
    """One line of the gradebook."""

    student: str
    notebook: str
    exercise: str
    status: str
    message: str


# ------------------------------------------------------------------ in the kernel
_CHECKS = None


def kernel_setup(names=None, first_answers=None) -> None:
    """First cell of every graded notebook: blocking on, figures off screen, the real checkers kept.

    ``first_answers`` are the predictions' first answers recorded in the
    submitted notebook (:mod:`cartpole_course.checks._first`): the checks judge
    those, not a later answer the notebook holds now.

    ``names`` are the checkers the notebook's checks call (None: every one). Only
    those are looked up, and so loaded: a checker module is imported on first use
    (:mod:`cartpole_course.checks`), and loading every chapter's would import
    torch, cvxpy and sympy into every kernel, about 4 s a notebook.
    """
    global _CHECKS
    import types

    if names is not None and (isinstance(names, str) or not all(isinstance(n, str) for n in names)):
        raise TypeError(f"names must be a list of checker names (str) or None, got {names!r}")
    os.environ["MPLBACKEND"] = "Agg"
    from . import checks

    checks.set_blocking(True)
    from .checks import _first

    _first.use_recorded(first_answers or {})
    wanted = [n for n in dir(checks) if not n.startswith("__")] if names is None else names
    _CHECKS = types.SimpleNamespace(**{n: getattr(checks, n) for n in wanted if hasattr(checks, n)})


def checker_names(sources) -> list[str]:
    """The names ``checks.<name>`` that the check cells ``sources`` (strings) use, sorted."""
    import re

    sources = list(sources)
    bad = [type(src).__name__ for src in sources if not isinstance(src, str)]
    if bad:
        raise TypeError(f"sources must be the check cells' source strings, got {', '.join(sorted(set(bad)))}")
    return sorted({m for src in sources for m in re.findall(r"\bchecks\.([A-Za-z_]\w*)", src)})


def run_check(grade_id: str, exercise: str, source: str, namespace: dict, stubs: list) -> None:
    """Run one check of the exercise source in the student's namespace and display its result."""
    from IPython.display import display

    from . import checks

    checks.set_blocking(True)
    ns = dict(namespace)
    ns["checks"] = _CHECKS if _CHECKS is not None else checks
    status, message = "passed", ""
    try:
        exec(compile(source, f"<check {grade_id}>", "exec"), ns)
    except KeyboardInterrupt:
        status, message = "timed out", "the check was stopped at the time limit of a cell"
    except SystemExit as exc:
        status, message = "error", f"the code called sys.exit({exc.code!r})"
    except BaseException as exc:  # noqa: BLE001  (a student's code can raise anything)
        text = str(exc)
        if isinstance(exc, (checks.NotAttempted, NotImplementedError)) or any(s and s in text for s in stubs):
            status, message = "not attempted", text
        elif isinstance(exc, AssertionError):  # CheckFailed, ReferenceBlocked, a plain assert
            status, message = "failed", text
        else:
            status, message = "error", f"{type(exc).__name__}: {text}"
    display({MIME: {"grade_id": grade_id, "exercise": exercise, "status": status, "message": message}},
            raw=True)


# ------------------------------------------------------------------ what to grade
def find_submissions(folder) -> list[tuple[str, Path | None, Path]]:
    """``(student, notebook or None, student's folder)`` for each submission, sorted.

    A top-level ``name.ipynb`` is the student ``name``; a folder is one student
    with every ``*.ipynb`` inside (None if there is none). Hidden files, Jupyter
    checkpoints and the grader's own outputs are skipped.
    """
    folder = Path(folder)
    out = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith(".") or entry.name in OUTPUTS:
            continue
        if entry.is_file() and entry.suffix == ".ipynb":
            out.append((entry.stem, entry, folder))
        elif entry.is_dir():
            notebooks = sorted(p for p in entry.rglob("*.ipynb")
                               if not any(part.startswith(".") for part in p.relative_to(entry).parts))
            out += [(entry.name, p, entry) for p in notebooks] or [(entry.name, None, entry)]
    return out


def load_sources(src_dir="exercises") -> dict:
    """Every exercise source, as ``{chapter: {"student": notebook JSON, "checks": [...], "stubs": [...]}}``."""
    import nbformat

    from . import exercisegen as gen

    sources = {}
    for src in sorted(Path(src_dir).glob("*.md")):
        nb, text = gen.read_source(src)
        student = gen.make_student(nb, str(src), text, src.stem)
        cells = gen.exercise_cells(nb, src.stem, str(src))
        checks = [{"grade_id": c.grade_id, "exercise": c.exercise, "source": student.cells[c.index].source}
                  for c in cells if c.role == "check"]
        sources[src.stem] = {"student": nbformat.writes(student), "checks": checks,
                             "stubs": gen.stub_messages(nb, str(src))}
    return sources


def identify(nb, path: Path, sources: dict) -> str | None:
    """Which exercise source a notebook is: its metadata, then its grade ids, then its file name."""
    if nb is not None:
        meta = nb.metadata.get("cartpole_course", {})
        name = Path(str(meta.get("source", ""))).stem
        if name in sources:
            return name
        for cell in nb.cells:
            gid = str(cell.get("metadata", {}).get("nbgrader", {}).get("grade_id", ""))
            for name, src in sources.items():
                if any(gid == c["grade_id"] or gid == c["grade_id"] + "-answer" for c in src["checks"]):
                    return name
    stem = path.stem
    for name in sorted(sources, key=len, reverse=True):
        if stem == name or stem.startswith(f"{name}-") or stem.endswith(f"_{name}") or stem.endswith(f"-{name}"):
            return name
    return None


def _is_check_cell(cell, ids: set, sources: set) -> str | None:
    """The grade id of a student's check cell (or "" for an unknown one), None if it is no check."""
    if cell.cell_type != "code":
        return None
    meta = cell.get("metadata", {})
    gid = meta.get("nbgrader", {}).get("grade_id")
    if gid in ids:
        return gid
    if cell.source in sources:
        return sources[cell.source]
    if "check" in meta.get("tags", []) or meta.get("cartpole_course", {}).get("role") == "check":
        return ""
    return None


def grading_notebook(student_nb, source: dict):
    """The notebook to run: a setup cell, the student's cells, and the source's checks in place of theirs.

    Returns ``(notebook, plan, origin)``: ``plan`` maps a cell index to its
    check, ``origin`` a cell index to the student's cell number (1-based). A
    check goes where the student's copy of it was, else after the student's
    answer cell, else at the end.
    """
    import nbformat

    checks = {c["grade_id"]: c for c in source["checks"]}
    by_source = {c["source"]: gid for gid, c in checks.items()}
    names = checker_names(c["source"] for c in source["checks"])
    from .checks._first import recorded_in

    first = recorded_in(student_nb)  # the predictions' first answers, as the student's checks recorded them
    cells = [nbformat.v4.new_code_cell(f"import cartpole_course.grade as {_GRADER}\n"
                                       f"{_GRADER}.kernel_setup({names!r}, first_answers={first!r})")]
    plan, placed, origin = {}, set(), {}
    present = {_is_check_cell(c, set(checks), by_source) for c in student_nb.cells}

    def place(gid):
        c = checks[gid]
        cells.append(nbformat.v4.new_code_cell(
            f"{_GRADER}.run_check({gid!r}, {c['exercise']!r}, {c['source']!r}, globals(), {source['stubs']!r})"))
        plan[len(cells) - 1] = c
        placed.add(gid)

    for number, cell in enumerate(student_nb.cells, 1):
        gid = _is_check_cell(cell, set(checks), by_source)
        if gid is not None:
            if gid and gid not in placed:
                place(gid)
            continue
        if cell.cell_type == "code":
            cells.append(nbformat.v4.new_code_cell(cell.source))
            origin[len(cells) - 1] = number
            answer = str(cell.get("metadata", {}).get("nbgrader", {}).get("grade_id", ""))
            if answer.endswith("-answer") and answer[:-7] in checks and answer[:-7] not in present:
                place(answer[:-7])  # the student deleted this check: put it back after the answer
    for gid in checks:
        if gid not in placed:
            place(gid)
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return nb, plan, origin


def _result(cell) -> dict | None:
    for out in cell.get("outputs", []):
        if out.get("output_type") == "display_data" and MIME in out.get("data", {}):
            data = out["data"][MIME]
            return json.loads(data) if isinstance(data, str) else dict(data)
    return None


def _first_error(cell) -> str | None:
    for out in cell.get("outputs", []):
        if out.get("output_type") == "error":
            return f"{out.get('ename', '')}: {out.get('evalue', '')}".strip()
    return None


def grade_notebook(nb, source: dict, cwd, cell_timeout: float = 120, notebook_timeout: float = 900) -> list[dict]:
    """Run one student notebook; return ``[{"exercise", "status", "message"}, ...]`` in the source's order."""
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError

    from .exercisegen import kernel_env

    gnb, plan, origin = grading_notebook(nb, source)
    results: dict[str, dict] = {}
    env = {**kernel_env(), "MPLBACKEND": "Agg", "CARTPOLE_COURSE_BLOCK_REFERENCES": "1"}
    client = NotebookClient(gnb, timeout=int(cell_timeout), kernel_name="python3", allow_errors=True,
                            interrupt_on_timeout=True, record_timing=False,
                            error_on_timeout={"ename": "CellTimeoutError", "evalue": "time limit", "traceback": []},
                            resources={"metadata": {"path": str(cwd)}})
    deadline = time.monotonic() + notebook_timeout
    stop, last_error = None, None  # (status, message) for every check not run yet
    from .exercisegen import quiet_kernel_stderr

    with quiet_kernel_stderr() as kernel_log:
        try:
            with client.setup_kernel(env=env, stderr=kernel_log):
                for index, cell in enumerate(gnb.cells):
                    remaining = deadline - time.monotonic()
                    if remaining <= 1:
                        stop = ("timed out", f"the notebook ran past its limit of {notebook_timeout:g} s")
                        break
                    limit = max(1, int(min(cell_timeout, remaining)))
                    client.timeout = limit
                    t0 = time.monotonic()
                    try:
                        client.execute_cell(cell, index)
                    except DeadKernelError:
                        where = f"cell {origin[index]}" if index in origin else "a check"
                        if index in plan:
                            results[plan[index]["grade_id"]] = {
                                "status": "error", "message": "the kernel died while this check ran (os._exit, "
                                "a crash, or out of memory)"}
                        stop = ("error", f"the kernel died in {where}; nothing after it ran")
                        break
                    timed_out = time.monotonic() - t0 >= limit - 0.5
                    if index in plan:
                        found = _result(cell)
                        if found is None:
                            found = ({"status": "timed out", "message": f"the check ran past {limit} s"} if timed_out
                                     else {"status": "error", "message": _first_error(cell) or "the check gave no result"})
                        if found["status"] == "error" and last_error:
                            found["message"] += f" (earlier, {last_error})"
                        results[plan[index]["grade_id"]] = found
                    elif index in origin:
                        err = _first_error(cell)
                        if timed_out:
                            last_error = f"cell {origin[index]} ran past {limit} s and was stopped"
                        elif err:
                            last_error = f"cell {origin[index]} raised {err}"
                    if timed_out and not _responds(client, cell, index):
                        stop = ("timed out", f"cell {origin.get(index, '?')} did not stop when interrupted; "
                                             "the kernel was shut down")
                        break
        except Exception as exc:  # the kernel would not start, say
            stop = stop or ("error", f"the notebook could not be run: {type(exc).__name__}: {exc}")
    rows = []
    for c in source["checks"]:
        r = results.get(c["grade_id"])
        if r is None:
            r = {"status": stop[0], "message": stop[1]} if stop else {"status": "error", "message": "not run"}
        rows.append({"exercise": c["exercise"], "status": r["status"], "message": r["message"]})
    return rows


def _responds(client, cell, index) -> bool:
    """After a time-out: does the kernel answer a trivial cell within 10 s?"""
    import nbformat

    probe = nbformat.v4.new_code_cell("pass")
    client.timeout = 10
    t0 = time.monotonic()
    try:
        client.execute_cell(probe, index)
    except Exception:
        return False
    return time.monotonic() - t0 < 9.5


def _grade_job(job) -> tuple[list[Row], float]:
    """Grade one submission (in a worker process): the rows and the seconds it took."""
    import tempfile

    import nbformat

    student, path, folder, sources, cell_timeout, notebook_timeout = job
    t0 = time.perf_counter()
    if path is None:
        return [Row(student, "", "", "error", "no notebook handed in (the folder is empty)")], 0.0
    label = str(path.relative_to(folder))
    try:
        nb = nbformat.read(path, as_version=4)
        problem = None
    except Exception as exc:  # not JSON, not a notebook
        nb, problem = None, f"the file is not a notebook that can be read ({type(exc).__name__}: {str(exc)[:200]})"
    name = identify(nb, path, sources)
    if name is None:
        why = problem or ("this is not one of the course's exercise notebooks (" + ", ".join(sources) + ")")
        return [Row(student, label, "", "error", why)], time.perf_counter() - t0
    source = sources[name]
    if problem:
        rows = [Row(student, label, c["exercise"], "error", problem) for c in source["checks"]]
        return rows, time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="grade-") as cwd:
        found = grade_notebook(nb, source, cwd, cell_timeout, notebook_timeout)
    return [Row(student, label, r["exercise"], r["status"], r["message"]) for r in found], time.perf_counter() - t0


def grade(submissions, *, src_dir="exercises", jobs: int | None = None, cell_timeout: float = 120,
          notebook_timeout: float = 900, log=print) -> tuple[list[Row], list[float]]:
    """Grade every submission; return the rows and the seconds each notebook took."""
    from .exercisegen import default_jobs

    sources = load_sources(src_dir)
    if not sources:
        raise SystemExit(f"grade: no exercise sources {src_dir}/*.md")
    subs = find_submissions(submissions)
    work = [(s, p, f, sources, cell_timeout, notebook_timeout) for s, p, f in subs]
    jobs = default_jobs() if jobs is None else max(1, jobs)
    log(f"grade: {len(work)} notebook(s) of {len({s for s, _, _ in subs})} student(s), {jobs} at a time")
    if jobs == 1 or len(work) <= 1:
        done = map(_grade_job, work)
    else:
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=jobs)
        done = pool.map(_grade_job, work)
    rows, seconds = [], []
    try:
        for (student, path, _, *_), (found, secs) in zip(work, done):
            rows += found
            if path is not None:
                seconds.append(secs)
            counts = collections.Counter(r.status for r in found)
            log(f"grade: {student} {'' if path is None else path.name}: "
                + ", ".join(f"{n} {s}" for s, n in counts.items()) + f" ({secs:.1f} s)")
    finally:
        if jobs > 1 and len(work) > 1:
            pool.shutdown()
    return rows, seconds


def write_gradebook(rows: list[Row], path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(Row.__dataclass_fields__))
        w.writeheader()
        for r in rows:
            w.writerow(asdict(r))


def _exercise_key(ex: str):
    return [int(p) if p.isdigit() else p for p in ex.replace("-", ".").split(".")]


def write_summary(rows: list[Row], path, seconds: list[float] = ()) -> None:
    """Per exercise: how many passed, each other status, and the commonest failure (what to re-teach)."""
    by_ex = collections.defaultdict(list)
    for r in rows:
        if r.exercise:
            by_ex[r.exercise].append(r)
    students = sorted({r.student for r in rows})
    lines = ["# Grading summary", "",
             f"{len(students)} student(s), {len({(r.student, r.notebook) for r in rows})} notebook(s).", "",
             "| exercise | students | " + " | ".join(STATUSES) + " | commonest failure |",
             "|---|---|" + "---|" * len(STATUSES) + "---|"]
    for ex in sorted(by_ex, key=_exercise_key):
        rs = by_ex[ex]
        counts = collections.Counter(r.status for r in rs)
        fails = collections.Counter(r.message.split("\n")[0].strip() for r in rs
                                    if r.status in ("failed", "error", "timed out"))
        common = ""
        if fails:
            msg, n = fails.most_common(1)[0]
            common = f"{msg[:160]}{'…' if len(msg) > 160 else ''} ({n}×)".replace("|", "\\|")
        lines.append(f"| {ex} | {len(rs)} | " + " | ".join(str(counts.get(s, 0)) for s in STATUSES)
                     + f" | {common} |")
    lines += ["", "| student | passed | of |", "|---|---|---|"]
    for s in students:
        rs = [r for r in rows if r.student == s]
        lines.append(f"| {s} | {sum(r.status == 'passed' for r in rs)} | {sum(bool(r.exercise) for r in rs)} |")
    unread = [r for r in rows if not r.exercise]
    if unread:
        lines += ["", "Not graded:", ""] + [f"- {r.student} {r.notebook}: {r.message}" for r in unread]
    if seconds:
        lines += ["", f"Grading took {sum(seconds):.0f} s of kernel time: {sum(seconds) / len(seconds):.1f} s per "
                      f"notebook on average, {max(seconds):.1f} s at most."]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cartpole_course.grade", description=__doc__.split("\n")[0])
    parser.add_argument("submissions", help="folder with one notebook or one folder per student")
    parser.add_argument("--out", default=None, help="where to write gradebook.csv and summary.md "
                                                    "(default: the submissions folder)")
    parser.add_argument("--exercises", default="exercises", help="folder of the exercise sources (*.md)")
    parser.add_argument("--jobs", type=int, default=None, help="notebooks graded at once (default 2)")
    parser.add_argument("--cell-timeout", type=float, default=120, help="seconds per cell (default 120)")
    parser.add_argument("--notebook-timeout", type=float, default=900, help="seconds per notebook (default 900)")
    args = parser.parse_args(argv)
    folder = Path(args.submissions)
    if not folder.is_dir():
        print(f"grade: error: {folder} is not a folder", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows, seconds = grade(folder, src_dir=args.exercises, jobs=args.jobs, cell_timeout=args.cell_timeout,
                          notebook_timeout=args.notebook_timeout)
    out = Path(args.out) if args.out else folder
    out.mkdir(parents=True, exist_ok=True)
    write_gradebook(rows, out / "gradebook.csv")
    write_summary(rows, out / "summary.md", seconds)
    print(f"grade: wrote {out / 'gradebook.csv'} and {out / 'summary.md'} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
