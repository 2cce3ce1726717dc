"""The exercise mix: how many of each chapter's graded exercises test understanding, and their minutes.

Each exercise source ``exercises/<chapter>.md`` opens with a table of its graded exercises (the ones
with a check cell)::

    | exercise | what you write | tools | kind | minutes |
    |---|---|---|---|---:|
    | 4.1 | the fixed point of the scalar Riccati equation, in closed form | math | derive | 30 |

``kind`` says what the exercise asks for. Five kinds test understanding (:data:`UNDERSTANDING`):
``derive`` a value the chapter does not print, ``predict`` an outcome before running it,
``explain`` what a figure or a number says, ``diagnose`` a fault or an unlabelled case, ``design``
(and defend) a choice that meets a specification. The sixth, ``transcribe``, turns a formula or a
procedure that the chapter or the exercise prints into code. ``minutes`` is the time a student who
has read the chapter needs, a whole number. A table without the two columns is read as "not
classified" (:attr:`ChapterMix.classified` is False); anything else that does not fit raises a
``ValueError`` that names the file and the row.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

#: The kinds that test understanding (issue 28).
UNDERSTANDING = ("derive", "predict", "explain", "diagnose", "design")
#: Turning a formula or procedure printed in the chapter into code.
TRANSCRIPTION = ("transcribe",)
KINDS = UNDERSTANDING + TRANSCRIPTION
#: The goal: at least this share of each chapter's graded exercises is understanding-type.
GOAL_SHARE = 0.5


@dataclass(frozen=True)
class ExerciseRow:
    """One graded exercise of a table; ``kind`` and ``minutes`` are None when the file is not classified."""

    chapter: str          # the file's stem: "lqr"
    exercise: str         # "4.1"
    kind: str | None
    minutes: int | None


@dataclass(frozen=True)
class ChapterMix:
    """The mix of one exercise source. The counts by kind are None when it is not classified."""

    chapter: str                          # the file's stem: "lqr"
    number: int                           # the chapter number of its exercises: 4 for "4.1"
    title: str                            # from "# Exercises 4: ...": "the linear quadratic regulator"
    graded: int                           # rows of the table
    understanding: int | None
    transcription: int | None
    minutes_understanding: int | None
    minutes_transcription: int | None

    @property
    def classified(self) -> bool:
        return self.understanding is not None

    @property
    def share_understanding(self) -> float | None:
        """Understanding-type exercises as a share of the graded ones (0 to 1), or None."""
        if not self.classified or self.graded == 0:
            return None
        return self.understanding / self.graded

    @property
    def meets_goal(self) -> bool | None:
        share = self.share_understanding
        return None if share is None else share >= GOAL_SHARE


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def read_table(path) -> tuple[str, list[ExerciseRow]]:
    """(title, rows) of the exercise table of one source; rows in the table's order.

    The table is the first one whose header starts with ``exercise``. Raises ``ValueError`` naming
    the file (and the row) when there is no such table, when only one of ``kind`` and ``minutes``
    is present, or when a row has an unknown kind, a minutes cell that is not a positive whole
    number, or an exercise number that is repeated.
    """
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    title = next((m[1] for m in (re.match(r"^# Exercises\s+\d+:\s*(.+)$", ln) for ln in lines) if m), path.stem)
    start = next((k for k, ln in enumerate(lines)
                  if ln.lstrip().startswith("|") and _cells(ln)[0].lower() == "exercise"), None)
    if start is None:
        raise ValueError(f"{path.name}: no exercise table (a Markdown table whose header starts with "
                         "'| exercise |')")
    header = [c.lower() for c in _cells(lines[start])]
    has_kind, has_minutes = "kind" in header, "minutes" in header
    if has_kind != has_minutes:
        missing = "minutes" if has_kind else "kind"
        raise ValueError(f"{path.name}, line {start + 1}: the table has '{'kind' if has_kind else 'minutes'}' "
                         f"but no '{missing}' column; add both or neither")
    rows, seen = [], set()
    for k in range(start + 2, len(lines)):          # start + 1 is the |---| line
        line = lines[k]
        if not line.lstrip().startswith("|"):
            break
        cells = _cells(line)
        where = f"{path.name}, line {k + 1}"
        if len(cells) != len(header):
            raise ValueError(f"{where}: {len(cells)} cells in a table of {len(header)} columns")
        exercise = cells[0]
        where = f"{path.name}, row {exercise!r} (line {k + 1})"
        if exercise in seen:
            raise ValueError(f"{where}: exercise {exercise} appears twice in the table")
        seen.add(exercise)
        kind = minutes = None
        if has_kind:
            kind = cells[header.index("kind")].lower()
            if kind not in KINDS:
                raise ValueError(f"{where}: unknown kind {kind!r}; expected one of {', '.join(KINDS)}")
            text = cells[header.index("minutes")]
            if not re.fullmatch(r"\d+", text) or int(text) == 0:
                raise ValueError(f"{where}: minutes must be a positive whole number, found {text!r}")
            minutes = int(text)
        rows.append(ExerciseRow(path.stem, exercise, kind, minutes))
    return title, rows


def _chapter_number(path: Path, rows: list[ExerciseRow]) -> int:
    numbers = {r.exercise.split(".")[0] for r in rows}
    if len(numbers) != 1 or not next(iter(numbers)).isdigit():
        raise ValueError(f"{path.name}: the exercises {[r.exercise for r in rows]} do not share one chapter "
                         "number (N.M with the same N)")
    return int(numbers.pop())


def summarise(path) -> tuple[ChapterMix, list[ExerciseRow]]:
    """The mix of one exercise source and its rows."""
    path = Path(path)
    title, rows = read_table(path)
    number = _chapter_number(path, rows)
    if rows and rows[0].kind is None:
        return ChapterMix(path.stem, number, title, len(rows), None, None, None, None), rows
    und = [r for r in rows if r.kind in UNDERSTANDING]
    tra = [r for r in rows if r.kind in TRANSCRIPTION]
    return ChapterMix(path.stem, number, title, len(rows), len(und), len(tra),
                      sum(r.minutes for r in und), sum(r.minutes for r in tra)), rows


def exercise_mix(exercises_dir) -> tuple[list[ChapterMix], list[ExerciseRow]]:
    """(per-chapter summaries, every row) of every ``exercises_dir/*.md``, in chapter-number order."""
    folder = Path(exercises_dir)
    sources = sorted(folder.glob("*.md"))
    if not sources:
        raise ValueError(f"{folder}: no exercise sources (*.md)")
    summaries, rows = [], []
    for path in sources:
        mix, chapter_rows = summarise(path)
        summaries.append(mix)
        rows.extend(chapter_rows)
    order = {m.chapter: m.number for m in summaries}
    summaries.sort(key=lambda m: m.number)
    rows.sort(key=lambda r: (order[r.chapter], [int(p) if p.isdigit() else 0 for p in r.exercise.split(".")]))
    return summaries, rows
