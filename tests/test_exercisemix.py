"""The exercise mix (cartpole_course/course/exercisemix.py): the parser on small sources, and the real tables.

The syllabus prints, per chapter, how many graded exercises test understanding and how many transcribe
(issue 28). Its numbers come from the table at the top of each exercises/<chapter>.md; these tests hold
the parser to its errors and the tables to the notebooks they describe: every row of a table is an
exercise with a check cell, and every check cell has its row.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from cartpole_course.course import exercisegen as gen
from cartpole_course.course.exercisemix import (KINDS, TRANSCRIPTION, UNDERSTANDING, exercise_mix, read_table,
                                                summarise)

ROOT = Path(__file__).resolve().parents[1]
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

    # Exercises 4: a small chapter

    Some words.

    """)


def write(tmp_path, table: str, name="small.md") -> Path:
    path = tmp_path / name
    path.write_text(HEADER + textwrap.dedent(table) + "\nMore words.\n\n| other | table |\n|---|---|\n| a | b |\n",
                    encoding="utf-8")
    return path


GOOD = """\
    | exercise | what you write | tools | kind | minutes |
    |---|---|---|---|---:|
    | 4.1 | a fixed point | math | derive | 30 |
    | 4.2 | one step | numpy | transcribe | 15 |
    | 4.3 | a recursion | numpy | Transcribe | 5 |
    | 4.4 | weights | python-control | design | 40 |
    """


def test_good_rows_and_their_summary(tmp_path):
    path = write(tmp_path, GOOD)
    title, rows = read_table(path)
    assert title == "a small chapter"
    assert [(r.chapter, r.exercise, r.kind, r.minutes) for r in rows] == [
        ("small", "4.1", "derive", 30), ("small", "4.2", "transcribe", 15),
        ("small", "4.3", "transcribe", 5), ("small", "4.4", "design", 40)]
    mix, _ = summarise(path)
    assert (mix.number, mix.graded, mix.understanding, mix.transcription) == (4, 4, 2, 2)
    assert (mix.minutes_understanding, mix.minutes_transcription) == (70, 20)
    assert mix.classified and mix.share_understanding == 0.5 and mix.meets_goal


def test_a_table_without_the_two_columns_is_not_classified(tmp_path):
    write(tmp_path, """\
        | exercise | what you write | tools |
        |---|---|---|
        | 4.1 | a fixed point | math |
        | 4.2 | one step | numpy |
        """, name="old.md")
    write(tmp_path, GOOD, name="new.md")
    (tmp_path / "first.md").write_text(HEADER.replace("Exercises 4", "Exercises 2") + textwrap.dedent("""\
        | exercise | what you write | kind | minutes |
        |---|---|---|---|
        | 2.1 | a prediction | predict | 10 |
        """), encoding="utf-8")
    summaries, rows = exercise_mix(tmp_path)
    assert [m.chapter for m in summaries] == ["first", "new", "old"]    # by chapter number, then name
    old = summaries[-1]
    assert not old.classified and old.graded == 2
    assert old.understanding is None and old.share_understanding is None and old.meets_goal is None
    assert [(r.exercise, r.kind, r.minutes) for r in rows if r.chapter == "old"] == [("4.1", None, None),
                                                                                     ("4.2", None, None)]
    assert rows[0].exercise == "2.1" and summaries[0].share_understanding == 1.0


def test_an_unknown_kind_names_the_file_and_the_row(tmp_path):
    path = write(tmp_path, GOOD.replace("| design |", "| guess |"))
    with pytest.raises(ValueError, match=r"small\.md, row '4\.4' .*unknown kind 'guess'.*derive"):
        read_table(path)
    with pytest.raises(ValueError, match=r"small\.md, row '4\.4'"):
        exercise_mix(tmp_path)


@pytest.mark.parametrize("bad", ["", "ten", "12.5", "0", "-5", "15 min"])
def test_bad_minutes_name_the_file_and_the_row(tmp_path, bad):
    path = write(tmp_path, GOOD.replace("| numpy | transcribe | 15 |", f"| numpy | transcribe | {bad} |"))
    with pytest.raises(ValueError, match=r"small\.md, row '4\.2' .*minutes must be a positive whole number"):
        read_table(path)


def test_other_malformed_tables(tmp_path):
    with pytest.raises(ValueError, match=r"one\.md, line \d+: the table has 'kind' but no 'minutes'"):
        read_table(write(tmp_path, """\
            | exercise | what you write | kind |
            |---|---|---|
            | 4.1 | a fixed point | derive |
            """, name="one.md"))
    with pytest.raises(ValueError, match=r"twice\.md, row '4\.1' .*appears twice"):
        read_table(write(tmp_path, GOOD.replace("| 4.2 |", "| 4.1 |"), name="twice.md"))
    with pytest.raises(ValueError, match=r"cells\.md, line \d+: 4 cells in a table of 5 columns"):
        read_table(write(tmp_path, GOOD.replace("| math | derive | 30 |", "| math | derive |"), name="cells.md"))
    none = tmp_path / "none.md"
    none.write_text(HEADER + "No table here.\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"none\.md: no exercise table"):
        read_table(none)


# -- The real exercise sources. --

def test_every_source_is_read():
    summaries, rows = exercise_mix(ROOT / "exercises")
    assert sorted(m.chapter for m in summaries) == sorted(p.stem for p in EXERCISES)
    assert len(rows) == sum(m.graded for m in summaries)
    for m in summaries:
        if m.classified:
            assert m.understanding + m.transcription == m.graded
            assert m.minutes_understanding + m.minutes_transcription == sum(
                r.minutes for r in rows if r.chapter == m.chapter)


def test_the_kinds_are_the_issues_five_and_transcription():
    assert set(UNDERSTANDING) == {"derive", "predict", "explain", "diagnose", "design"}
    assert TRANSCRIPTION == ("transcribe",) and set(KINDS) == set(UNDERSTANDING) | set(TRANSCRIPTION)


@pytest.mark.parametrize("path", EXERCISES, ids=[p.stem for p in EXERCISES])
def test_every_classified_row_has_a_known_kind_and_minutes(path):
    _, rows = read_table(path)   # raises on an unknown kind or bad minutes
    for r in rows:
        assert (r.kind is None) == (r.minutes is None)
        if r.kind is not None:
            assert r.kind in KINDS and isinstance(r.minutes, int) and 0 < r.minutes <= 240, r


@pytest.mark.parametrize("path", EXERCISES, ids=[p.stem for p in EXERCISES])
def test_the_table_lists_exactly_the_exercises_with_a_check_cell(path):
    """A check cell is a code cell tagged ``check``; the generator assigns it its exercise number
    (exercisegen.exercise_cells), the same number the grader reports."""
    nb, _ = gen.read_source(path)
    checked = {c.exercise for c in gen.exercise_cells(nb, path.stem, str(path)) if c.role == "check"}
    _, rows = read_table(path)
    listed = {r.exercise for r in rows}
    assert listed == checked, (
        f"{path.name}: in the table without a check cell {sorted(listed - checked)}; "
        f"with a check cell but not in the table {sorted(checked - listed)}")
