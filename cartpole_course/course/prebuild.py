"""Execute the book's chapters into jupyter-cache, several at a time, before the build.

``python -m cartpole_course.prebuild`` (run by ``make book``) adds every chapter
of ``_toc.yml`` to the jupyter-cache in ``_build/.jupyter_cache``, exactly as
myst-nb reads it, and runs those that have no cached result in ``--jobs``
kernels at once (default 2), each in its chapter's folder with the timeout of
``_config.yml``. ``jupyter-book build`` (``execute_notebooks: cache``) then
finds every chapter cached and executes nothing, so each chapter still runs
once per build; only the order changes. A chapter that fails is left
uncached: the build runs it again and reports the error as usual.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml

__all__ = ["chapters", "toc_files", "prebuild", "main"]


def toc_files(root: Path) -> list[str]:
    """Every file named in ``root/_toc.yml`` (without suffix), root first, in the book's order."""
    toc = yaml.safe_load((Path(root) / "_toc.yml").read_text(encoding="utf-8"))
    files = [toc["root"]]

    def walk(entries):
        for entry in entries or []:
            if "file" in entry:
                files.append(entry["file"])
            for key in ("chapters", "sections"):
                walk(entry.get(key))

    for key in ("parts", "chapters", "sections"):
        walk(toc.get(key))
    return files


def chapters(root: Path) -> list[Path]:
    """The notebooks of ``_toc.yml`` (MyST markdown with a kernelspec, or .ipynb), root first."""
    out = []
    for f in toc_files(root):
        for suffix in (".ipynb", ".md"):
            p = root / f"{f}{suffix}"
            if p.exists():
                text = p.read_text(encoding="utf-8") if suffix == ".md" else ""
                if suffix == ".ipynb" or ("kernelspec" in text.split("\n---", 2)[0] and "{code-cell}" in text):
                    out.append(p.resolve())
                break
    return out


def _run(job):
    """Worker: execute one chapter and cache it; return (path, seconds, error or None)."""
    path, cache_path, timeout, allow_errors = job
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    from .exercisegen import quiet_kernel_stderr

    cache = get_cache(cache_path)
    record = cache.get_project_record(path)
    nb = cache.get_project_notebook(path).nb
    meta = nb.metadata.get("execution", {})  # as jupyter-cache's single_nb_execution (meta_override)
    client = NotebookClient(nb, timeout=meta.get("timeout", timeout), allow_errors=meta.get("allow_errors", allow_errors),
                            record_timing=False, resources={"metadata": {"path": str(Path(path).parent)}})
    t0 = time.perf_counter()
    try:
        with quiet_kernel_stderr() as stderr:
            client.execute(stderr=stderr)
    except (CellExecutionError, CellTimeoutError) as exc:
        return path, time.perf_counter() - t0, f"{type(exc).__name__}: {str(exc)[:2000]}"
    seconds = time.perf_counter() - t0
    cache.cache_notebook_bundle(CacheBundleIn(nb, record.uri, data={"execution_seconds": seconds}),
                                check_validity=False, overwrite=True)
    return path, seconds, None


def prebuild(root=".", build="_build", jobs: int = 2, log=print) -> int:
    """Execute every uncached chapter; return how many failed."""
    from jupyter_cache import get_cache

    root = Path(root).resolve()
    config = yaml.safe_load((root / "_config.yml").read_text(encoding="utf-8")) or {}
    execute = config.get("execute", {})
    if execute.get("execute_notebooks", "auto") != "cache":
        log("prebuild: _config.yml does not execute into the cache; nothing to do")
        return 0
    cache_path = str((root / build / ".jupyter_cache").resolve())
    cache = get_cache(cache_path)
    todo = []
    for path in chapters(root):
        read = {"name": "myst_nb_md", "type": "plugin"} if path.suffix == ".md" else None
        cache.add_nb_to_project(str(path), read_data=read)
        try:
            cache.match_cache_notebook(cache.get_project_notebook(str(path)).nb)
        except KeyError:
            todo.append(str(path))
    if not todo:
        log("prebuild: every chapter is cached")
        return 0
    work = [(p, cache_path, int(execute.get("timeout", 30)), bool(execute.get("allow_errors", False))) for p in todo]
    t0 = time.perf_counter()
    jobs = max(1, min(jobs, len(work)))
    log(f"prebuild: executing {len(work)} chapter(s), {jobs} at a time")
    if jobs == 1:
        results = map(_run, work)
    else:
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=jobs)
        results = pool.map(_run, work)
    failed = 0
    for path, seconds, err in results:
        name = Path(path).relative_to(root)
        if err:
            failed += 1
            log(f"prebuild: {name} failed after {seconds:.1f} s (the build will run it again and show why): "
                f"{err.splitlines()[0] if err else ''}")
        else:
            log(f"prebuild: {name} executed in {seconds:.1f} s")
    if jobs > 1:
        pool.shutdown()
    log(f"prebuild: {len(work)} chapter(s) in {time.perf_counter() - t0:.1f} s")
    return failed


def main(argv=None) -> int:
    from .exercisegen import default_jobs

    parser = argparse.ArgumentParser(prog="python -m cartpole_course.prebuild", description=__doc__.split("\n")[0])
    parser.add_argument("root", nargs="?", default=".", help="the book's folder (with _config.yml, _toc.yml)")
    parser.add_argument("--build", default="_build", help="the build folder (default _build)")
    parser.add_argument("--jobs", type=int, default=None, help="chapters run at once (default 2)")
    args = parser.parse_args(argv)
    prebuild(args.root, args.build, default_jobs() if args.jobs is None else args.jobs)
    return 0  # a failed chapter fails the build itself, with its traceback


if __name__ == "__main__":
    sys.exit(main())
