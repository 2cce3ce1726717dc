"""`make handout` (exercisegen.handout) gives students every notebook, the package and no solutions."""

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import nbformat
import pytest

from cartpole_course import _results, exercisegen

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted((ROOT / "exercises").glob("*.md"))


def test_the_handout_has_every_student_notebook_and_no_solution(tmp_path):
    out = exercisegen.handout(ROOT / "exercises", tmp_path / "handout", log=lambda *a: None)
    assert SOURCES, "no exercise sources found"
    got = sorted(p.stem for p in (out / "student").glob("*.ipynb"))
    assert got == [p.stem for p in SOURCES]
    for src in SOURCES:
        nb, source = exercisegen.read_source(src)
        inside = exercisegen.solution_lines(nb, str(src))
        # a solution line that also appears outside the solutions (given code) is not a secret
        secret = [t for t in set(inside) if len(t) > 12 and source.count(t) == inside.count(t)]
        text = (out / "student" / f"{src.stem}.ipynb").read_text(encoding="utf-8")
        code = "\n".join(c.source for c in nbformat.reads(text, as_version=4).cells if c.cell_type == "code")
        for message in exercisegen.stub_messages(nb, str(src)):
            assert f'raise NotImplementedError("{message}")' in code, f"{src.name}: no stub for {message!r}"
        leaked = [line for line in secret if line in text]
        assert not leaked, f"{src.name}: solution lines in the handout: {leaked[:3]}"
    assert not list(out.rglob("*solution*")), "a solution file is in the handout"
    assert (out / "cartpole_course" / "course" / "checks" / "__init__.py").exists()
    assert (out / "requirements.txt").exists() and (out / "README.md").exists()
    assert not list(out.rglob("__pycache__"))


def test_the_handout_zip_holds_the_same_files(tmp_path):
    out = exercisegen.handout(ROOT / "exercises", tmp_path / "handout", log=lambda *a: None)
    on_disk = {p.relative_to(out.parent).as_posix() for p in out.rglob("*") if p.is_file()}
    with zipfile.ZipFile(f"{out}.zip") as z:
        zipped = {n for n in z.namelist() if not n.endswith("/")}
    assert zipped == on_disk


def test_a_second_handout_replaces_the_first(tmp_path):
    out = tmp_path / "handout"
    exercisegen.handout(ROOT / "exercises", out, log=lambda *a: None)
    (out / "student" / "stale.ipynb").write_text("{}", encoding="utf-8")
    exercisegen.handout(ROOT / "exercises", out, log=lambda *a: None)
    assert not (out / "student" / "stale.ipynb").exists()


# ------------------------------------------------ the stored studies the handout ships

STUDY_READERS = sorted((ROOT / "exercises").glob("*.md")) + sorted((ROOT / "cartpole_course" / "course" / "checks").glob("*.py"))


def _reads(path: Path) -> tuple[set, set]:
    """The studies that a file reads (``load_results("NAME")``) and the stored files it asks them for."""
    text = path.read_text(encoding="utf-8")
    calls = re.findall(r"\bload_results\(", text)
    studies = set(re.findall(r"\bload_results\(\s*[\"'](\w+)[\"']", text))
    assert len(calls) == len(re.findall(r"\bload_results\(\s*[\"']\w+[\"']", text)), (
        f"{path.relative_to(ROOT)}: load_results(...) with a name that is not a string literal; the test "
        "cannot tell which study the handout must ship")
    for other in ("results_root(", "StoredStudy(", "RESULTS", "experiments import"):
        assert other not in text, f"{path.relative_to(ROOT)}: reads stored results through {other!r}; use load_results"
    files = {f"{n}.npz" for n in re.findall(r"\.arrays\(\s*[\"'](\w+)[\"']", text)}
    files |= set(re.findall(r"\.file\(\s*[\"']([\w.]+)[\"']", text))
    return studies, files


def test_every_study_an_exercise_or_checker_reads_is_shipped():
    """Every ``load_results("NAME")`` of exercises/*.md and cartpole_course/checks/*.py names a study of
    exercisegen.HANDOUT_RESULTS, and every file they read of it is listed there (else the handout lacks it)."""
    shipped = exercisegen.HANDOUT_RESULTS
    read = set()
    for path in STUDY_READERS:
        studies, files = _reads(path)
        read |= studies
        missing = sorted(studies - set(shipped))
        assert not missing, (f"{path.relative_to(ROOT)} reads the stored studies {missing}, which the handout does "
                             "not ship: add them to exercisegen.HANDOUT_RESULTS")
        listed = {f for s in studies for f in shipped[s]}
        assert files <= listed, (f"{path.relative_to(ROOT)} reads {sorted(files - listed)} of {sorted(studies)}, "
                                 "which the handout does not ship: add them to exercisegen.HANDOUT_RESULTS")
    assert read, "no exercise reads a stored study: this test has nothing to check"
    assert set(shipped) == read, f"the handout ships studies that nothing reads: {sorted(set(shipped) - read)}"


def test_the_handout_ships_only_the_listed_stored_files_unchanged(tmp_path):
    out = exercisegen.handout(ROOT / "exercises", tmp_path / "handout", log=lambda *a: None)
    got = {p.relative_to(out / "results").as_posix() for p in (out / "results").rglob("*") if p.is_file()}
    want = {f"{s}/{f}" for s, files in exercisegen.HANDOUT_RESULTS.items() for f in ("summary.json", *files)}
    assert got == want
    size = 0
    for rel in sorted(got):
        shipped, stored = out / "results" / rel, _results.results_root() / rel
        assert shipped.read_bytes() == stored.read_bytes(), rel
        seal = json.loads((shipped.parent / "summary.json").read_text()).get("integrity", {}).get("files", {})
        if shipped.name != "summary.json" and shipped.name in seal:
            assert hashlib.sha256(shipped.read_bytes()).hexdigest() == seal[shipped.name], rel
        size += shipped.stat().st_size
    assert size < 3e6, f"the handout's results/ holds {size / 1e6:.1f} MB; ship only what the exercises read"


def test_a_missing_stored_study_stops_the_handout_and_keeps_the_last_one(tmp_path):
    out = exercisegen.handout(ROOT / "exercises", tmp_path / "handout", log=lambda *a: None)
    with pytest.raises(FileNotFoundError, match=r"the handout needs .*summary\.json.*studies \w+ --full"):
        exercisegen.handout(ROOT / "exercises", out, results=tmp_path / "empty", log=lambda *a: None)
    assert (out / "student").is_dir() and (out / "results").is_dir()


def test_a_changed_stored_file_stops_the_handout(tmp_path):
    study, files = next(iter(exercisegen.HANDOUT_RESULTS.items()))
    copy = tmp_path / "results" / study
    copy.mkdir(parents=True)
    for name in ("summary.json", *files):
        (copy / name).write_bytes((_results.results_root() / study / name).read_bytes())
    with (copy / files[0]).open("ab") as f:
        f.write(b"\0")
    for other in list(exercisegen.HANDOUT_RESULTS)[1:]:
        shutil.copytree(_results.results_root() / other, tmp_path / "results" / other)
    with pytest.raises(ValueError, match=rf"{files[0]} is not the file that the study {study} wrote"):
        exercisegen.handout(ROOT / "exercises", tmp_path / "handout", results=tmp_path / "results",
                            log=lambda *a: None)


# ------------------------------------ the handout works on its own, away from the repository

#: Run first in every process that uses the handout: the handout's folder first on sys.path, the
#: repository's editable install (a finder in site-packages, which would serve any module missing from
#: the handout out of the repository) removed, and every file or folder that the process opens or lists
#: in the repository (outside the venv, which lives there) recorded.
BOOTSTRAP = """\
import os, sys
HANDOUT, REPO = {handout!r}, {repo!r}
assert "cartpole_course" not in sys.modules, "cartpole_course was imported before the handout was set up"
assert not os.environ.get("CARTPOLE_COURSE_RESULTS"), "CARTPOLE_COURSE_RESULTS is set"
sys.meta_path[:] = [f for f in sys.meta_path if not getattr(f, "__module__", "").startswith("__editable__")]


def _under(path, folder):
    return (os.path.abspath(os.fsdecode(path) or ".") + os.sep).startswith(folder + os.sep)


# the handout first; nothing of the repository but the venv (which lives in it)
sys.path[:] = [HANDOUT] + [p for p in sys.path if os.path.abspath(p or ".") != HANDOUT
                           and (not _under(p, REPO) or _under(p, sys.prefix))]
sys.path_importer_cache.clear()
_TOUCHED = []


def _audit(event, args):
    if event in ("open", "os.listdir", "os.scandir") and args and isinstance(args[0], (str, bytes, os.PathLike)):
        if _under(args[0], REPO) and not _under(args[0], sys.prefix):
            _TOUCHED.append(os.path.abspath(os.fsdecode(args[0])))


sys.addaudithook(_audit)
import cartpole_course
assert cartpole_course.__file__.startswith(HANDOUT + os.sep), cartpole_course.__file__
"""

#: Run last: every module of the package came from the handout, and nothing was read from the repository.
FINISH = """\
import os, sys
_outside = sorted(n for n, m in list(sys.modules.items()) if n.split(".")[0] == "cartpole_course"
                  and getattr(m, "__file__", None) and not m.__file__.startswith(HANDOUT + os.sep))
assert not _outside, f"modules not from the handout: {_outside}"
assert not _TOUCHED, f"read from the repository: {sorted(set(_TOUCHED))[:5]}"
print("handout-only: OK")
"""


def _handout_env(handout: Path) -> dict:
    """Our environment with PYTHONPATH = the handout only and no CARTPOLE_COURSE_RESULTS."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONSAFEPATH", _results.ENV)}
    env["PYTHONPATH"] = str(handout)
    return env


@pytest.fixture(scope="module")
def handout_dir(tmp_path_factory):
    out = exercisegen.handout(ROOT / "exercises", tmp_path_factory.mktemp("away") / "handout", log=lambda *a: None)
    assert ROOT not in out.resolve().parents, f"{out} is inside the repository"
    return out.resolve()


def test_every_checker_module_loads_and_reads_its_studies_from_the_handout(handout_dir):
    """A quick smoke test of every chapter: its checker module imports from the handout's own copy of the
    package, in a process that has only the handout (``python -I``, cwd in the handout, no editable install,
    no CARTPOLE_COURSE_RESULTS), and every shipped study loads from the handout's results/ with the files
    that the exercises read, through the checkers' own readers. Every chapter's solutions run in full from
    the handout in test_the_solutions_pass_every_check_from_the_handout_alone (slow)."""
    body = """
from cartpole_course import checks, load_results
from cartpole_course._results import results_root
from cartpole_course.exercisegen import HANDOUT_RESULTS
import importlib
for m in checks.CHAPTER_MODULES:
    importlib.import_module(f"cartpole_course.checks.{m}")
assert str(results_root()).startswith(HANDOUT + os.sep), results_root()
for study, files in HANDOUT_RESULTS.items():
    stored = load_results(study)
    assert str(stored.path).startswith(HANDOUT + os.sep) and stored.name == study
    for name in files:
        stored.arrays(name[:-4]) if name.endswith(".npz") else stored.file(name).read_bytes()
from cartpole_course.checks import value_based
from cartpole_course.lqr_trees import LQRTree
value_based._mountain_car_policy(104), value_based.report004_curves()
LQRTree.load(load_results("lqr_trees").file("tree.npz"))
"""
    code = BOOTSTRAP.format(handout=str(handout_dir), repo=str(ROOT)) + body + FINISH
    proc = subprocess.run([sys.executable, "-I", "-c", code], cwd=handout_dir / "student",
                          env=_handout_env(handout_dir), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "handout-only: OK" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("chapter", [p.stem for p in SOURCES], ids=[p.stem for p in SOURCES])
def test_the_solutions_pass_every_check_from_the_handout_alone(handout_dir, chapter):
    """Every chapter's solution notebook runs, every cell and every check (with the course's answers
    blocked, as when grading), in a kernel that has only the handout: the handout built in a temporary
    folder outside the repository, cwd its ``student/``, PYTHONPATH = the handout, no
    CARTPOLE_COURSE_RESULTS, the repository's editable install removed from the import system, and
    nothing opened or listed in the repository (outside its venv). Every check prints "passed".

    About 80 s for the twelve chapters on two cores (lqr_trees ~9 s, value_based ~4 s: the two whose
    exercises and checkers read stored studies), hence ``slow``; the quick guard without it is
    test_every_checker_module_loads_and_reads_its_studies_from_the_handout."""
    from nbclient import NotebookClient

    src = ROOT / "exercises" / f"{chapter}.md"
    nb, text = exercisegen.read_source(src)
    solution = exercisegen.make_solution(nb, str(src), text, chapter)
    n_checks = sum(1 for c in solution.cells if c.cell_type == "code" and "check" in c.metadata.get("tags", []))
    assert n_checks, f"{src.name} has no check cell"
    solution.cells.insert(0, nbformat.v4.new_code_cell(BOOTSTRAP.format(handout=str(handout_dir), repo=str(ROOT))))
    solution.cells.append(nbformat.v4.new_code_cell(FINISH))
    env = {k: v for k, v in _handout_env(handout_dir).items() if k != "MPLBACKEND"}
    env["CARTPOLE_COURSE_BLOCK_REFERENCES"] = "1"
    client = NotebookClient(solution, timeout=600, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(handout_dir / "student")}})
    with exercisegen.quiet_kernel_stderr() as stderr:
        client.execute(env=env, stderr=stderr)
    outputs = ["".join(o.get("text", "") for o in c.outputs if o.get("output_type") == "stream")
               for c in solution.cells if c.cell_type == "code" and "check" in c.metadata.get("tags", [])]
    failed = [out for out in outputs if "passed" not in out]
    assert len(outputs) == n_checks and not failed, failed
    assert "handout-only: OK" in "".join(o.get("text", "") for o in solution.cells[-1].outputs)
