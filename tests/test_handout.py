"""`make handout` (exercisegen.handout) gives students every notebook, the package and no solutions."""

import zipfile
from pathlib import Path

import nbformat

from cartpole_course import exercisegen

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
    assert (out / "cartpole_course" / "checks" / "__init__.py").exists()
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
