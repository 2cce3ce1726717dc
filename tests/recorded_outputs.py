"""A record of each chapter's outputs, so that `make test` can check a chapter's reproducibility with one run.

nbval proves that a second run of a chapter prints what the build printed. The
build of a *previous* checkout proves the same, if its outputs were kept: a
chapter whose inputs are unchanged since that run, and whose outputs now are
the same, has been run twice with the same result. This module keeps, for
each chapter, two digests in ``tests/data/chapter_outputs.json``:

* ``inputs``: SHA-256 of everything a chapter's outputs depend on: its own
  source, every file of the package, every stored study in ``results/``,
  ``requirements.txt`` and ``_config.yml``, and the sanitizer below;
* ``outputs``: SHA-256 of the chapter's outputs as nbval compares them:
  every text output (streams, ``text/*``, glued values, HTML, SVG, JSON),
  sanitised by ``tests/nbval_sanitize.cfg`` (addresses, timings, progress
  bars, uuids), with PNG and JPEG left out and the cells tagged
  ``nbval-ignore-output`` skipped, as nbval leaves them out, and streams
  coalesced per name as nbval coalesces them;
* ``run``: which execution the record was taken from (the time jupyter-cache
  stored it). A build that still holds that very execution is not a second
  run, so it is rerun under nbval (as right after ``make record-outputs``).

``tests/test_notebooks.py`` then skips nbval's rerun of a chapter whose inputs
digest is the recorded one and whose outputs digest equals the record; every
other chapter (edited, or any package change, or another CPU that rounds
differently) is rerun under nbval as before. ``make test-all`` reruns every
chapter regardless. ``make record-outputs``, after ``make book``, writes the
record from the build.

``python tests/recorded_outputs.py --check`` prints, per chapter, whether the
build matches the record.
"""

from __future__ import annotations

import configparser
import hashlib
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORD = Path(__file__).resolve().parent / "data" / "chapter_outputs.json"
SANITIZE = Path(__file__).resolve().parent / "nbval_sanitize.cfg"

#: MIME types nbval does not compare (images) or whose value is random by design (widget model ids)
SKIPPED_MIME = ("image/png", "image/jpeg", "application/vnd.jupyter.widget-view+json")

#: Cell tags whose outputs nbval does not compare
IGNORED_TAGS = {"nbval-ignore-output", "nbval-skip"}

#: Set to 1 (``make test-all``) to rerun every chapter under nbval, whatever the record says.
FORCE_VARIABLE = "CARTPOLE_COURSE_RERUN_CHAPTERS"


def _sanitizers():
    parser = configparser.ConfigParser(interpolation=None)
    parser.read(SANITIZE, encoding="utf-8")
    return [(re.compile(parser[s]["regex"]), parser[s]["replace"]) for s in parser.sections()]


def sanitize(text: str, rules=None) -> str:
    """``text`` with every sanitizer of nbval_sanitize.cfg applied, in the file's order (as nbval does)."""
    for pattern, replace in rules if rules is not None else _sanitizers():
        text = pattern.sub(replace, text)
    return text


def _text(value) -> str:
    if isinstance(value, list):
        return "".join(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True)


def outputs_digest(nb) -> str:
    """SHA-256 of a notebook's compared outputs, cell by cell, sanitised.

    Streams are coalesced per name, as nbval does (``coalesce_streams``): a
    kernel sends printed text in chunks whose split, and whose place among the
    displayed outputs, depend on timing. So each cell's digest takes the whole
    text of each stream, then the displayed outputs in their order.
    """
    rules = _sanitizers()
    h = hashlib.sha256()
    for i, cell in enumerate(nb.cells):
        if cell.get("cell_type") != "code":
            continue
        h.update(f"\0cell {i}\0".encode())
        if IGNORED_TAGS & set(cell.get("metadata", {}).get("tags", [])):
            continue  # nbval compares nothing of this cell's outputs (a timing table, say)
        streams: dict[str, str] = {}
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                streams[out.get("name")] = streams.get(out.get("name"), "") + _text(out.get("text", ""))
        for name in sorted(streams):
            h.update(f"\0stream {name}\0{sanitize(streams[name], rules)}".encode())
        for out in cell.get("outputs", []):
            kind = out.get("output_type")
            if kind in ("display_data", "execute_result"):
                h.update(f"\0{kind}\0".encode())
                for mime in sorted(out.get("data", {})):
                    if mime in SKIPPED_MIME:
                        continue
                    h.update(f"{mime}\0{sanitize(_text(out['data'][mime]), rules)}\0".encode())
            elif kind == "error":
                h.update(f"\0error\0{out.get('ename')}\0{sanitize(out.get('evalue', ''), rules)}".encode())
    return h.hexdigest()


def _shared_files() -> list[Path]:
    files = [p for p in (ROOT / "cartpole_course").rglob("*") if p.is_file() and "__pycache__" not in p.parts
             and p.suffix != ".pyc"]
    files += [p for p in (ROOT / "results").rglob("*") if p.is_file()]
    files += [ROOT / "requirements.txt", ROOT / "_config.yml", SANITIZE]
    return sorted(files)


_SHARED = None


def _shared_digest() -> str:
    global _SHARED
    if _SHARED is None:
        h = hashlib.sha256()
        for p in _shared_files():
            h.update(f"\0{p.relative_to(ROOT).as_posix()}\0".encode())
            h.update(p.read_bytes())
        _SHARED = h.hexdigest()
    return _SHARED


def inputs_digest(src: Path) -> str:
    """SHA-256 of what chapter ``src`` depends on: its source, the package, results/, the pins and the config."""
    h = hashlib.sha256(_shared_digest().encode())
    h.update(f"\0{src.relative_to(ROOT).as_posix()}\0".encode())
    h.update(Path(src).read_bytes())
    return h.hexdigest()


def load_record() -> dict:
    if not RECORD.exists():
        return {}
    return json.loads(RECORD.read_text(encoding="utf-8"))


def run_id(src: Path) -> str | None:
    """Which execution of ``src`` the build holds: when jupyter-cache stored it (None without a cache)."""
    cache_dir = ROOT / "_build" / ".jupyter_cache"
    if not (cache_dir / "global.db").exists():
        return None
    import jupytext
    from jupyter_cache import get_cache

    try:
        return get_cache(str(cache_dir)).match_cache_notebook(jupytext.read(src)).created.isoformat()
    except KeyError:
        return None


def same_as_recorded(src: Path, nb, record: dict | None = None, run: str | None = "current") -> tuple[bool, str]:
    """(whether this build's run of ``src`` repeats the recorded run, and why not).

    ``run`` is the build's execution (:func:`run_id`, looked up by default).
    """
    record = load_record() if record is None else record
    entry = record.get(src.relative_to(ROOT).as_posix())
    if entry is None:
        return False, "no recorded run"
    run = run_id(src) if run == "current" else run
    if run is None or run == entry.get("run"):
        return False, "the build holds the recorded execution itself (or an unknown one), not a second run"
    if entry["inputs"] != inputs_digest(src):
        return False, "its inputs changed since the recorded run"
    if entry["outputs"] != outputs_digest(nb):
        return False, "its outputs differ from the recorded run's (another CPU, or a chapter that is not repeatable)"
    return True, "same inputs and outputs as the recorded run"


def _chapters_and_builds():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_notebooks import chapter_sources, executed_chapter

    return [(src, executed_chapter(src)) for src in chapter_sources()]


def record() -> dict:
    """The record of the current build (every chapter must have been built)."""
    out = {}
    for src, nb in _chapters_and_builds():
        if nb is None:
            raise SystemExit(f"no executed copy of {src.relative_to(ROOT)} in _build/: run `make book` first")
        out[src.relative_to(ROOT).as_posix()] = {"inputs": inputs_digest(src), "outputs": outputs_digest(nb),
                                                 "run": run_id(src)}
    return out


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write tests/data/chapter_outputs.json from the build")
    parser.add_argument("--check", action="store_true", help="say, per chapter, whether the build matches it")
    args = parser.parse_args(argv)
    if args.record:
        data = record()
        RECORD.parent.mkdir(parents=True, exist_ok=True)
        RECORD.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        print(f"recorded {len(data)} chapters in {RECORD.relative_to(ROOT)}")
    if args.check or not args.record:
        rec = load_record()
        for src, nb in _chapters_and_builds():
            ok, why = (False, "not built") if nb is None else same_as_recorded(src, nb, rec)
            print(f"  {src.relative_to(ROOT)}: {'one run is enough' if ok else 'nbval reruns it'} ({why})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
