"""Run the notebooks again and compare with their stored outputs (nbval).

(a) Every chapter of the book. The outputs to compare with are those of the
    build: jupyter-cache's record of the chapter (_build/.jupyter_cache), or
    _build/jupyter_execute/ when there is no cache. (myst-nb writes the
    notebooks in jupyter_execute/ without outputs when it takes them from the
    cache, so the cache is the reliable source.) The executed notebook is
    copied next to its chapter, so that it runs in the chapter's folder, as in
    the build.
(b) Every solution notebook, exercises/solutions/*.ipynb, as `make exercises`
    wrote it (run in its own folder, as there), with the course's own answers
    blocked in the checks, as `make exercises` and the grader run them, and
    under the kernel choice (torch's, OpenBLAS's, numpy's) they were run with:
    `make test` runs them under the foreign-CPU mode (tests/foreign_env.py).

Output that legitimately differs between runs (memory addresses, timings,
figure reprs, animation ids, progress bars) is sanitised with
tests/nbval_sanitize.cfg. Images are not compared (nbval's default).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import pytest
import yaml
from book_support import ON_CI, ROOT, missing, toc_files  # noqa: F401

pytestmark = pytest.mark.book

BUILD = ROOT / "_build"
SANITIZE = Path(__file__).resolve().parent / "nbval_sanitize.cfg"


def _is_notebook(path: Path) -> bool:
    if path.suffix == ".ipynb":
        return True
    text = path.read_text(encoding="utf-8")
    return text.startswith("---") and "kernelspec" in text.split("\n---", 2)[0] or "{code-cell}" in text


def chapter_sources() -> list[Path]:
    out = []
    for f in toc_files():
        for suffix in (".md", ".ipynb"):
            p = ROOT / f"{f}{suffix}"
            if p.exists() and _is_notebook(p):
                out.append(p)
    return out


def executed_chapter(src: Path):
    """The chapter as the last build executed it, with its outputs (or None)."""
    import jupytext

    nb = jupytext.read(src)
    cache_dir = BUILD / ".jupyter_cache"
    if (cache_dir / "global.db").exists():
        from jupyter_cache import get_cache

        try:
            _, merged = get_cache(str(cache_dir)).merge_match_into_notebook(nb)
            return merged
        except KeyError:
            return None
    executed = BUILD / "jupyter_execute" / src.relative_to(ROOT).with_suffix(".ipynb")
    if executed.exists():
        nb = nbformat.read(executed, as_version=4)
        if any(c.get("outputs") for c in nb.cells if c.cell_type == "code"):
            return nb
    return None


from cartpole_course.studies._study import ARITHMETIC_VARIABLES as ARITHMETIC  # noqa: E402


def run_nbval(notebook: Path, timeout: int = 900, block_references: bool = False, arithmetic=None) -> None:
    """nbval on ``notebook``; ``arithmetic`` (a dict of :data:`ARITHMETIC` variables) is the kernel choice
    the stored outputs were computed with: the rerun uses the same, so that it compares like with like."""
    cmd = [sys.executable, "-m", "pytest", "--nbval", str(notebook), "-p", "no:cacheprovider",
           "--nbval-sanitize-with", str(SANITIZE), "--nbval-current-env",
           "--nbval-cell-timeout", "300", "-q", "-o", "addopts="]
    # the kernel must draw figures inline, as in the build: no MPLBACKEND=Agg from conftest.py
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    if block_references:  # as `make exercises` ran them, and as the grader does
        env["CARTPOLE_COURSE_BLOCK_REFERENCES"] = "1"
    if arithmetic is not None:
        env = {k: v for k, v in env.items() if k not in ARITHMETIC} | dict(arithmetic)
    proc = subprocess.run(cmd, cwd=notebook.parent, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        pytest.fail(f"nbval found differences in {notebook.name}:\n{proc.stdout[-8000:]}\n{proc.stderr[-2000:]}",
                    pytrace=False)


CHAPTERS = chapter_sources()
SOLUTIONS = sorted((ROOT / "exercises").glob("*.md"))


@pytest.mark.parametrize("src", CHAPTERS, ids=[p.stem for p in CHAPTERS])
def test_chapter_reruns_identically(src):
    """The chapter's outputs are those of a second run: nbval's rerun, or a recorded earlier run of the same inputs.

    A chapter whose inputs (source, package, results/, pins) are those of the run recorded in
    tests/data/chapter_outputs.json, and whose build printed the recorded outputs, has run twice with the same
    outputs: the build is the second run (tests/recorded_outputs.py). Every other chapter is rerun under nbval.
    ``CARTPOLE_COURSE_RERUN_CHAPTERS=1`` (``make test-all``) reruns every chapter.
    """
    import recorded_outputs

    nb = executed_chapter(src)
    if nb is None:
        missing(f"no executed copy of {src.relative_to(ROOT)} in {BUILD.name}/: run `make book` first")
    if os.environ.get(recorded_outputs.FORCE_VARIABLE, "") in ("", "0"):
        same, _ = recorded_outputs.same_as_recorded(src, nb)
        if same:
            return
    fd, name = tempfile.mkstemp(prefix=f"_nbval_{src.stem}_", suffix=".ipynb", dir=src.parent)
    os.close(fd)
    copy = Path(name)
    try:
        nbformat.write(nb, copy)
        run_nbval(copy)
    finally:
        copy.unlink(missing_ok=True)


@pytest.mark.parametrize("src", SOLUTIONS, ids=[p.stem for p in SOLUTIONS])
def test_solution_reruns_identically(src):
    notebook = ROOT / "exercises" / "solutions" / f"{src.stem}.ipynb"
    if not notebook.exists():
        missing(f"no {notebook.relative_to(ROOT)}: run `make exercises` first")
    meta = nbformat.read(notebook, as_version=4).metadata.get("cartpole_course", {})
    if not meta.get("executed"):
        pytest.fail(f"{notebook.relative_to(ROOT)} was written without running it; run `make exercises`")
    # `make test` runs the solutions under the foreign-CPU mode: rerun them under the arithmetic they were run
    # with (a training run's scores legitimately differ between CPUs; its rerun on one must not)
    run_nbval(notebook, block_references=True, arithmetic=meta.get("arithmetic"))
