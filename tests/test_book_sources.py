"""The chapter sources themselves (no build needed): how much of their code the reader can see.

A chapter folds away helper code (plots, tables) with the cell tags
``hide-input``, ``hide-cell``, ``remove-input`` or ``remove-cell``. The lesson
must stay on the page, so at most half of a chapter's code lines may be hidden
(issue 13). Lines are counted without blank lines and comment-only lines.
"""

from __future__ import annotations

import re

import pytest
from book_support import ROOT, toc_files

jupytext = pytest.importorskip("jupytext")

HIDING_TAGS = {"hide-input", "hide-cell", "remove-input", "remove-cell"}
MAX_HIDDEN_SHARE = 0.25  # issue 25: hidden code under a quarter in every chapter

#: Chapters that are known to be above the limit, with the reason (none at present).
EXPECTED_TO_FAIL: dict[str, str] = {}


def _chapters() -> list[str]:
    out = []
    for f in toc_files():
        path = ROOT / f"{f}.md"
        if path.exists() and "{code-cell}" in path.read_text(encoding="utf-8"):
            out.append(f)
    return out


def code_line_counts(path) -> tuple[int, int]:
    """(hidden, total) counts of code lines in a MyST notebook (blank and comment-only lines excluded)."""
    nb = jupytext.read(path)
    hidden = total = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        n = sum(1 for line in cell.source.splitlines() if line.strip() and not line.strip().startswith("#"))
        total += n
        if HIDING_TAGS & set(cell.metadata.get("tags", [])):
            hidden += n
    return hidden, total


def hidden_share(path) -> float:
    hidden, total = code_line_counts(path)
    return hidden / total if total else 0.0


def test_line_counter_on_a_small_notebook(tmp_path):
    src = tmp_path / "small.md"
    src.write_text(
        "---\njupytext:\n  text_representation:\n    extension: .md\n    format_name: myst\n"
        "kernelspec:\n  display_name: Python 3\n  language: python\n  name: python3\n---\n\n"
        "# Small\n\n```{code-cell} ipython3\nx = 1\n\n# a comment\ny = 2\n```\n\n"
        "```{code-cell} ipython3\n:tags: [hide-input]\n\nplot(x)\n```\n\n"
        "```{code-cell} ipython3\n---\ntags: [remove-cell, other]\n---\nz = 3\nw = 4\n```\n",
        encoding="utf-8")
    assert code_line_counts(src) == (3, 5)


CHAPTERS = _chapters()


@pytest.mark.parametrize(
    "chapter",
    [pytest.param(c, marks=pytest.mark.xfail(reason=EXPECTED_TO_FAIL[c], strict=True))
     if c in EXPECTED_TO_FAIL else c for c in CHAPTERS],
    ids=[c.split("/")[-1] for c in CHAPTERS])
def test_at_most_a_quarter_of_the_code_is_hidden(chapter):
    hidden, total = code_line_counts(ROOT / f"{chapter}.md")
    share = hidden / total if total else 0.0
    assert share <= MAX_HIDDEN_SHARE, (
        f"{chapter}.md hides {hidden} of its {total} code lines ({share:.0%}); at most "
        f"{MAX_HIDDEN_SHARE:.0%} may be hidden. Show the lesson's code; hide only plots and tables.")


def test_references_parse_and_every_citation_is_in_them():
    from pybtex.database import parse_file

    keys = set(parse_file(str(ROOT / "references.bib")).entries)
    cited = set()
    for page in (ROOT / "book").glob("*.md"):
        for group in re.findall(r"\{cite(?::\w+)?\}`([^`]+)`", page.read_text(encoding="utf-8")):
            cited |= {k.strip() for k in group.split(",")}
    assert cited, "no citations found"
    assert not cited - keys, f"cited but not in references.bib: {sorted(cited - keys)}"


def test_chapters_check_stored_studies_by_raising():
    """A chapter recomputes a stored study with ``verified()``, which raises on a disagreement, never with
    ``verify()``, whose failed checks a cell could print for the reader to see."""
    sources = sorted((ROOT / "book").glob("*.md")) + sorted((ROOT / "cartpole_course" / "chapters").glob("*.py"))
    offenders = [f"{p.relative_to(ROOT)}:{i}" for p in sources
                 for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
                 if ".verify(" in line or "DIFFERS" in line]
    assert not offenders, f"use StoredStudy.verified() instead: {offenders}"


# -- Verdict words (issue 25): a glued word must not flip under an explanation that stays fixed. --

def _conditional_word_glues(path):
    """(name, branch) for every ``glue(name, "a" if c else "b")`` whose branch does not start a sentence."""
    import ast

    nb = jupytext.read(path)
    trees = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        src = "\n".join(line for line in cell.source.splitlines() if not line.lstrip().startswith(("%", "!")))
        try:
            trees.append(ast.parse(src))
        except SyntaxError:
            continue
    # glue itself, and the chapter's own wrappers of it (``def record(name, value): glue(name, ...)``)
    gluers = {"glue"} | {f.name for t in trees for f in ast.walk(t) if isinstance(f, ast.FunctionDef)
                         and any(isinstance(c, ast.Call) and getattr(c.func, "id", "") == "glue" for c in ast.walk(f))}
    out = []
    for tree in trees:
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and getattr(node.func, "id", "") in gluers and len(node.args) >= 2):
                continue
            name = node.args[0].value if isinstance(node.args[0], ast.Constant) else ast.unparse(node.args[0])
            stack = [node.args[1]]
            while stack:
                v = stack.pop()
                if isinstance(v, ast.IfExp):
                    stack += [v.body, v.orelse]
                    continue
                text = v.value if isinstance(v, ast.Constant) and isinstance(v.value, str) else (
                    "".join(p.value for p in v.values if isinstance(p, ast.Constant))
                    if isinstance(v, ast.JoinedStr) else None)
                # a branch with no letter ("-", or an f-string of numbers only) formats a number, not a verdict
                if (text is not None and v is not node.args[1] and any(ch.isalpha() for ch in text)
                        and not text[:1].isupper()):
                    out.append((name, text))
    return out


def test_the_word_checker_finds_a_word_that_would_flip(tmp_path):
    src = tmp_path / "small.md"
    src.write_text(
        "---\njupytext:\n  text_representation:\n    extension: .md\n    format_name: myst\n"
        "kernelspec:\n  display_name: Python 3\n  language: python\n  name: python3\n---\n\n"
        "```{code-cell} ipython3\nglue('w', 'meets' if ok else 'misses', display=False)\n"
        "glue('s', 'The tree meets the goal.' if ok else f'The tree misses it by {d}.', display=False)\n"
        "glue('n', 3.0, display=False)\n```\n\n"
        "```{code-cell} ipython3\ndef record(name, value):\n    glue(name, value, display=False)\n\n"
        "record('r', 'holds' if ok else 'fails')\n```\n", encoding="utf-8")
    assert sorted(_conditional_word_glues(src)) == [("r", "fails"), ("r", "holds"), ("w", "meets"), ("w", "misses")]


@pytest.mark.parametrize("chapter", CHAPTERS, ids=[c.split("/")[-1] for c in CHAPTERS])
def test_no_glued_verdict_word_flips_under_fixed_prose(chapter):
    words = _conditional_word_glues(ROOT / f"{chapter}.md")
    assert not words, (
        f"{chapter}.md glues words chosen by a condition into a sentence whose explanation is fixed: {words}. "
        "Either compute the whole sentence (each branch a sentence, explanation included) or state the verdict "
        "in the text and check it with cartpole_course.chapters.prose.frozen(...).")


# -- The rules that decide a lab's verdicts are shown, not hidden (issue 25, part 4). --

LAB_CHAPTERS = [c for c in CHAPTERS if re.search(r"^## Lab", (ROOT / f"{c}.md").read_text(encoding="utf-8"), re.M)]


@pytest.mark.parametrize("chapter", LAB_CHAPTERS, ids=[c.split("/")[-1] for c in LAB_CHAPTERS])
def test_every_lab_shows_the_code_that_decides_its_verdicts(chapter):
    text = (ROOT / f"{chapter}.md").read_text(encoding="utf-8")
    lab = text[re.search(r"^## Lab", text, re.M).start():]
    assert "show_source(" in lab, (
        f"{chapter}.md has a lab but never shows the rule behind its verdicts: add a 'How this table is computed' "
        "cell that calls cartpole_course.chapters.prose.show_source(<the function that decides it>).")


# -- The glossary is linked from the chapters (issue 25, part 2). --

MIN_TERM_LINKS = 3


@pytest.mark.parametrize("chapter", LAB_CHAPTERS, ids=[c.split("/")[-1] for c in LAB_CHAPTERS])
def test_every_chapter_links_its_terms_to_the_glossary(chapter):
    """Every lesson chapter (the ones with a lab; not the syllabus or the sources appendix)."""
    n = len(re.findall(r"\{term\}`", (ROOT / f"{chapter}.md").read_text(encoding="utf-8")))
    assert n >= MIN_TERM_LINKS, (
        f"{chapter}.md links {n} terms to the glossary; link at least {MIN_TERM_LINKS} (a term's first use: "
        "{term}`TD error`, or {term}`the error <TD error>`).")
