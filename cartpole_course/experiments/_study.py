"""The study layer: a spec for every study, one :class:`Budget` type, and ``results/`` with provenance.

A study is a function ``run(budget, out) -> dict`` registered with
:func:`study`, with two budgets: ``book`` (what a chapter may run live) and
``full`` (the reports' size). :func:`run_study` runs it, times it, and writes

* the study's own files (small arrays as ``.npz``, policies as ``.pt`` state
  dicts) into ``out``;
* ``summary.json``: the study's name, the command that made it, the package
  commit, the date, the machine (cores, Python, numpy, torch), the wall time,
  the budget (config) and the seeds, then the headline ``metrics`` the run
  returned.

``python -m cartpole_course.experiments NAME --full`` writes into
``results/NAME/`` of the repository (those files are committed, and never
edited by hand); without ``--full`` into ``_build/experiments/NAME/``.
:func:`load_results` reads a stored study back for a chapter, and
:meth:`StoredStudy.provenance` says in one sentence which command made it.

Each study also registers a ``verify(stored) -> list of Check`` that recomputes
part of the stored results (for example one seed's first episodes) and compares;
``tests/test_results.py`` runs it for every stored study, so a stale or
hand-edited results file fails.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import platform
import shutil
import subprocess
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["RESULTS", "Budget", "Check", "StoredStudy", "Study", "get_study", "jsonable", "load_results",
           "run_study", "studies", "study"]

#: The repository's results folder (next to the package).
ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "results"


# --------------------------------------------------------------- the budget
@dataclass(frozen=True)
class Budget:
    """How big one run of a study is: the same type for every study.

    The common sizes have fields of their own; whatever else a study needs goes
    in ``extra`` (for example ``{"alphas": [0.1, 0.2, 0.5]}``). Unused fields
    stay None.
    """

    seeds: int
    """Independent runs, seeds 0 .. seeds - 1."""
    episodes: int | None = None
    """Training episodes (or epochs) per run."""
    max_episode_steps: int | None = None
    """Step limit of the training episodes."""
    test_episodes: int | None = None
    """Test episodes per trained policy."""
    test_steps: int | None = None
    """Step limit of the test episodes."""
    extra: Mapping = field(default_factory=dict)
    """Study-specific sizes."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "extra":
                if not isinstance(v, Mapping):
                    raise TypeError(f"Budget.extra must be a mapping, got {type(v).__name__}")
                object.__setattr__(self, "extra", dict(v))
                continue
            if v is None and f.name != "seeds":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"Budget.{f.name} must be an integer >= 1, got {v!r}")

    def __getitem__(self, key):
        """A size by name: a field, or an entry of ``extra``."""
        if key in self.extra:
            return self.extra[key]
        if key in {f.name for f in dataclasses.fields(self)} and key != "extra":
            return getattr(self, key)
        raise KeyError(f"this budget has no size {key!r}; it has {sorted(self.as_dict())}")

    def replace(self, **changes) -> "Budget":
        """A copy with some sizes changed (an unknown name goes to ``extra``)."""
        names = {f.name for f in dataclasses.fields(self)}
        extra = dict(self.extra)
        extra.update({k: v for k, v in changes.items() if k not in names})
        return dataclasses.replace(self, extra=extra, **{k: v for k, v in changes.items() if k in names})

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "extra"}
        out = {k: v for k, v in out.items() if v is not None}
        out.update(self.extra)
        return out

    def describe(self) -> str:
        """The budget in words, for a chapter."""
        parts = [f"{self.seeds} run{'s' if self.seeds != 1 else ''}"]
        if self.episodes:
            parts.append(f"× {self.episodes} episodes")
        if self.max_episode_steps:
            parts.append(f"of at most {self.max_episode_steps} steps")
        text = " ".join(parts)
        if self.test_episodes:
            text += f", tested on {self.test_episodes} episodes"
            if self.test_steps:
                text += f" of {self.test_steps} steps"
            text += " per run"
        if self.extra:
            text += "; " + ", ".join(f"{k} {v}" for k, v in self.extra.items())
        return text


# ------------------------------------------------------------ the registry
@dataclass(frozen=True)
class Check:
    """One comparison of a recomputed number (or array) with the stored one."""

    what: str
    stored: object
    recomputed: object
    exact: bool = True
    rtol: float = 0.0

    @property
    def ok(self) -> bool:
        a, b = np.asarray(self.stored), np.asarray(self.recomputed)
        if a.shape != b.shape:
            return False
        if self.exact:
            return bool(np.array_equal(a, b, equal_nan=True))
        return bool(np.allclose(a, b, rtol=self.rtol, atol=0.0, equal_nan=True))

    def __str__(self):
        how = "exactly" if self.exact else f"within rtol {self.rtol:g}"
        return f"{self.what}: {'agrees' if self.ok else 'DIFFERS'} {how}"


@dataclass(frozen=True)
class Study:
    """A registered study: its function, budgets and check."""

    name: str
    run: Callable
    """``run(budget, out: Path) -> dict``: writes its files into ``out``, returns the summary's
    ``config``, ``seeds`` and ``metrics`` (and anything else worth keeping)."""
    book: Budget
    full: Budget
    chapter: str
    """The label of the chapter that shows it (``"ch-rewards"``)."""
    description: str
    verify: Callable | None = None
    """``verify(stored: StoredStudy) -> list of Check``: recompute part of the stored results."""

    def budget(self, size: str) -> Budget:
        if size not in ("book", "full"):
            raise ValueError(f"size must be 'book' or 'full', got {size!r}")
        return self.book if size == "book" else self.full


_REGISTRY: dict = {}


def study(name: str, *, book: Budget, full: Budget, chapter: str, verify: Callable | None = None):
    """Decorator: register ``run(budget, out) -> dict`` as the study ``name``.

    The function's docstring's first line is the study's description.
    """
    def register(fn):
        if name in _REGISTRY and _REGISTRY[name].run.__qualname__ != fn.__qualname__:
            raise RuntimeError(f"study {name!r} is defined twice")
        doc = (fn.__doc__ or "").strip().splitlines()
        _REGISTRY[name] = Study(name, fn, book, full, chapter, doc[0] if doc else "", verify)
        return fn

    return register


def studies() -> dict:
    """Every study of the package, by name (importing every study module once)."""
    import importlib
    import pkgutil

    from . import __path__ as here

    for info in pkgutil.iter_modules(here):
        if not info.name.startswith("_"):
            importlib.import_module(f"cartpole_course.experiments.{info.name}")
    return dict(sorted(_REGISTRY.items()))


def get_study(name: str) -> Study:
    known = studies()
    if name not in known:
        raise ValueError(f"unknown study {name!r}; known: {', '.join(known)}")
    return known[name]


# -------------------------------------------------------------- provenance
def jsonable(value):
    """Plain JSON values (numpy scalars and arrays as Python numbers and lists; NaN as null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable({f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    if isinstance(value, Path):
        return str(value)
    return value


def _git(*args) -> str | None:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def package_commit() -> dict:
    """The commit the package was at, and whether its code had uncommitted changes."""
    commit = _git("rev-parse", "HEAD")
    dirty = _git("status", "--porcelain", "--", "cartpole_course")
    return {"commit": commit, "package_modified": bool(dirty) if dirty is not None else None}


def machine() -> dict:
    """What the results were computed on."""
    import numpy

    info = {"cores": os.cpu_count(), "python": platform.python_version(), "numpy": numpy.__version__,
            "platform": platform.platform(), "processor": platform.machine()}
    try:
        import torch

        info["torch"] = torch.__version__
    except ImportError:  # pragma: no cover
        info["torch"] = None
    return info


def run_study(name: str, size: str = "book", out=None, *, command: str | None = None) -> dict:
    """Run a study at ``size`` ("book" or "full") and write its files and ``summary.json`` into ``out``.

    ``out`` defaults to ``results/NAME`` for the full size and
    ``_build/experiments/NAME`` for the book's. The folder is emptied first, so
    nothing stale survives next to the new files.
    """
    spec = get_study(name)
    budget = spec.budget(size)
    if out is None:
        out = RESULTS / name if size == "full" else ROOT / "_build" / "experiments" / name
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    start_date = _dt.datetime.now(_dt.timezone.utc)
    package = package_commit()  # the code that runs is the code at the start (a later commit does not change it)
    start = time.perf_counter()
    returned = spec.run(budget, out)
    seconds = time.perf_counter() - start
    if not isinstance(returned, Mapping) or "metrics" not in returned:
        raise TypeError(f"study {name!r}: run() must return a dict with 'metrics' (and 'config', 'seeds')")
    summary = {
        "study": name,
        "size": size,
        "command": command or f"python -m cartpole_course.experiments {name}" + (" --full" if size == "full" else ""),
        "package": package,
        "date": start_date.isoformat(timespec="seconds"),
        "machine": machine(),
        "wall_seconds": round(seconds, 1),
        "budget": budget.as_dict(),
        "chapter": spec.chapter,
        **{k: v for k, v in returned.items()},
    }
    summary.setdefault("seeds", list(range(budget.seeds)))
    summary.setdefault("config", {})
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n")
    return summary


# ------------------------------------------------------------------ reading
class StoredStudy:
    """A study's stored results: ``summary`` (the dict of ``summary.json``) and its files."""

    def __init__(self, path: Path):
        self.path = Path(path)
        file = self.path / "summary.json"
        if not file.exists():
            raise FileNotFoundError(
                f"no stored results at {self.path}: run `python -m cartpole_course.experiments "
                f"{self.path.name} --full`")
        self.summary = json.loads(file.read_text())
        self.name = self.summary["study"]

    @property
    def metrics(self) -> dict:
        return self.summary["metrics"]

    @property
    def budget(self) -> Budget:
        d = dict(self.summary["budget"])
        names = {f.name for f in dataclasses.fields(Budget)} - {"extra"}
        return Budget(**{k: v for k, v in d.items() if k in names},
                      extra={k: v for k, v in d.items() if k not in names})

    def arrays(self, name: str) -> dict:
        """The arrays of ``NAME.npz``, as a dict of ndarrays."""
        file = self.path / f"{name}.npz"
        if not file.exists():
            have = sorted(p.stem for p in self.path.glob("*.npz"))
            raise FileNotFoundError(f"{self.name} stored no {name}.npz; it has {have}")
        with np.load(file, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}

    def file(self, name: str) -> Path:
        return self.path / name

    def provenance(self) -> str:
        """One sentence: which command made these results, when, where and how long it took."""
        s = self.summary
        m = s["machine"]
        commit = (s["package"].get("commit") or "unknown")[:10]
        minutes = s["wall_seconds"] / 60
        took = f"{minutes:.1f} min" if minutes >= 1 else f"{s['wall_seconds']:.0f} s"
        return (f"Stored results of `{s['command']}`, run on {s['date'][:10]} at package commit {commit} "
                f"({m['cores']} cores, Python {m['python']}, torch {m['torch']}; {took}).")

    def verify(self) -> list:
        """Recompute part of these results (the study's ``verify``) and compare."""
        spec = get_study(self.name)
        if spec.verify is None:
            raise RuntimeError(f"study {self.name!r} has no verify function")
        return spec.verify(self)


def load_results(name: str, root=None) -> StoredStudy:
    """The stored full-size results of study ``name`` (``results/NAME``)."""
    return StoredStudy(Path(root or RESULTS) / name)
