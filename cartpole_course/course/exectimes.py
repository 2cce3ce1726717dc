"""Print how long each chapter of the book took to execute.

``python -m cartpole_course.exectimes _build`` (run by ``make book``) prints each
chapter's execution time and their total. It reads the execution report that
myst-nb keeps in Sphinx's environment (``_build/.doctrees/environment.pickle``:
the time of the run whose outputs the build used, fresh or from the cache) and,
for a chapter missing there, the record of jupyter-cache
(``_build/.jupyter_cache``), which holds the time of the chapter's last run.
"""

from __future__ import annotations

import os
import pickle
import sys
from datetime import datetime
from pathlib import Path

__all__ = ["chapter_times", "format_table", "main"]


def _from_cache(build: Path) -> list[tuple[str, float | None, datetime | None]]:
    path = build / ".jupyter_cache"
    if not (path / "global.db").exists():
        return []
    from jupyter_cache import get_cache

    cache = get_cache(str(path))
    rows = []
    for record in cache.list_project_records():
        if not Path(record.uri).exists():
            continue  # a chapter that has since been removed
        try:
            cached = cache.get_cached_project_nb(record.uri)
        except KeyError:
            cached = None
        seconds = cached.data.get("execution_seconds") if cached is not None else None
        rows.append((record.uri, seconds, cached.created if cached is not None else None))
    return rows


def _from_environment(build: Path) -> list[tuple[str, float | None, datetime | None]]:
    path = build / ".doctrees" / "environment.pickle"
    if not path.exists():
        return []
    try:
        with open(path, "rb") as f:
            env = pickle.load(f)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, ValueError) as exc:
        raise ValueError(f"{path}: expected Sphinx's pickled build environment, but found a damaged or foreign "
                         f"pickle ({type(exc).__name__}: {exc}); delete it and rebuild the book") from None
    rows = []
    for docname, data in sorted(getattr(env, "nb_metadata", {}).items()):
        exec_data = data.get("exec_data")
        if exec_data:
            when = datetime.fromtimestamp(exec_data["mtime"]) if exec_data.get("mtime") else None
            rows.append((env.doc2path(docname), exec_data.get("runtime"), when))
    return rows


def chapter_times(build="_build") -> list[tuple[str, float | None, datetime | None]]:
    """(chapter path, execution seconds or None, when it ran) for each executed chapter."""
    build = Path(build)
    rows = {str(Path(uri).resolve()): (uri, sec, when) for uri, sec, when in _from_cache(build)}
    for uri, sec, when in _from_environment(build):
        key = str(Path(uri).resolve())
        if sec is not None or key not in rows:
            rows[key] = (uri, sec, when)
    return sorted(rows.values(), key=lambda r: str(r[0]))


def format_table(rows, root=None) -> str:
    """A plain-text table of the times and their total."""
    root = Path(root or os.getcwd()).resolve()
    lines = ["Chapter execution times:"]
    total = 0.0
    for uri, seconds, when in rows:
        p = Path(uri).resolve()
        name = str(p.relative_to(root)) if p.is_relative_to(root) else str(p)
        when_s = f"  (ran {when:%Y-%m-%d %H:%M:%S})" if when else ""
        lines.append(f"  {name:<40} {'?' if seconds is None else f'{seconds:7.1f} s'}{when_s}")
        total += seconds or 0.0
    lines.append(f"  {'total':<40} {total:7.1f} s")
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    build = argv[0] if argv else "_build"
    rows = chapter_times(build)
    if not rows:
        print(f"exectimes: no execution records under {build}/ (was the book built?)")
        return 0
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
