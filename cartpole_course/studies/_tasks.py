"""Where a study's work runs: its independent tasks, in this process, on N processes, or on a Dask cluster.

A study splits its work into **tasks** that do not depend on one another (a
seed batch of one configuration, a row of a basin grid, one dynamic program):
each is a function of its own arguments, seeded on its own. How the work is
split is a function of the study's budget alone; where the tasks run is the
command's choice::

    python -m cartpole_course.studies NAME --full --jobs 4
    python -m cartpole_course.studies NAME --full --scheduler tcp://10.0.0.5:8786
    python -m cartpole_course.studies --all --full --jobs 2

A study calls :func:`run_tasks` with its list of :func:`task` objects and gets
the results back in the same order, wherever they ran. :func:`running_on`
chooses the place for a block (``run_study`` uses it).

Each task runs with one BLAS thread and one torch thread, in this process as on
a worker: the thread count can change how a reduction is split, and so the
last bits of a sum. So a task computes the same bits wherever it runs on the
same kind of CPU, and the stored results do not depend on ``--jobs`` or on the
cluster (``tests/test_study_tasks.py`` checks both).
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass, field

__all__ = ["Place", "Task", "current_place", "run_tasks", "running_on", "task"]


@dataclass(frozen=True)
class Task:
    """One independent piece of a study: ``fn(*args, **kwargs)`` (``fn`` importable, arguments picklable)."""

    fn: object
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)

    def __call__(self):
        return _run_one(self.fn, self.args, self.kwargs)


def task(fn, *args, **kwargs) -> Task:
    """A :class:`Task` that calls ``fn(*args, **kwargs)``."""
    if not callable(fn):
        raise TypeError(f"a task needs a function, got {type(fn).__name__}")
    return Task(fn, args, kwargs)


@dataclass(frozen=True)
class Place:
    """Where :func:`run_tasks` runs tasks: ``jobs`` local processes, or the Dask ``scheduler`` at an address."""

    jobs: int = 1
    scheduler: str | None = None

    def __post_init__(self):
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or not (self.jobs >= 1 or self.jobs == -1):
            raise ValueError(f"jobs must be an integer >= 1 (or -1: one per core), got {self.jobs!r}")
        if self.scheduler is not None and (not isinstance(self.scheduler, str) or "://" not in self.scheduler):
            raise ValueError(f"scheduler must be a Dask scheduler address such as tcp://HOST:8786, "
                             f"got {self.scheduler!r}")

    def describe(self) -> str:
        if self.scheduler:
            return f"the Dask cluster at {self.scheduler}"
        return "this process" if self.jobs == 1 else f"{self.jobs if self.jobs > 0 else os.cpu_count()} processes"


_PLACE = [Place()]
#: Tasks run so far in the current :func:`running_on` block, by label: (count, seconds of work).
_LOG: list = [None]


def current_place() -> Place:
    """Where tasks run now (this process, unless inside :func:`running_on`)."""
    return _PLACE[-1]


@contextlib.contextmanager
def running_on(jobs: int = 1, scheduler: str | None = None):
    """Run the tasks of the block on ``jobs`` processes, or on the Dask cluster at ``scheduler``.

    Yields a dict that collects, per label given to :func:`run_tasks`, how many
    tasks ran and the seconds each took (the study's summary records it, so a
    reader can see the split and project the cost on N workers).
    """
    place = Place(jobs, scheduler)
    log: dict = {}
    client = None
    if place.scheduler:
        try:
            from dask.distributed import Client
        except ImportError as exc:  # pragma: no cover - dask[distributed] is pinned in requirements.txt
            raise RuntimeError("--scheduler needs dask[distributed] (pip install 'dask[distributed]')") from exc
        try:
            client = Client(place.scheduler, timeout="20s", set_as_default=False)
        except OSError as exc:
            raise RuntimeError(f"no Dask scheduler answers at {place.scheduler} ({exc}); start one with "
                               f"`dask scheduler` and workers with `dask worker {place.scheduler}`") from None
    _PLACE.append(place)
    outer, _LOG[0] = _LOG[0], log
    try:
        if client is not None:
            with client.as_current():
                yield log
        else:
            yield log
    finally:
        _PLACE.pop()
        _LOG[0] = outer
        if client is not None:
            client.close()


def _run_one(fn, args, kwargs):
    """``fn(*args, **kwargs)`` with one BLAS and one torch thread, and its seconds."""
    import sys

    from threadpoolctl import threadpool_limits

    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else None
    start = time.perf_counter()
    with threadpool_limits(1):
        if torch is not None:
            torch.set_num_threads(1)
        try:
            _PLACE.append(Place())  # a task's own run_tasks calls run in the task's process
            try:
                out = fn(*args, **kwargs)
            finally:
                _PLACE.pop()
        finally:
            if torch is not None and before is not None:
                torch.set_num_threads(before)
    return out, time.perf_counter() - start


def run_tasks(tasks, label: str = "tasks") -> list:
    """Run independent :class:`Task` objects where :func:`current_place` says; their results, in order.

    Parameters
    ----------
    tasks : sequence of Task
        Made with :func:`task`. Their number and arguments must depend on the
        study's budget only, never on where they run.
    label : str
        A name for this set of tasks, in the summary's record of the split.
    """
    tasks = list(tasks)
    bad = [type(t).__name__ for t in tasks if not isinstance(t, Task)]
    if bad:
        raise TypeError(f"run_tasks takes Task objects (made with task(fn, *args)), got {bad[0]}")
    place = current_place()
    if not tasks:
        return []
    if place.scheduler is None and (place.jobs == 1 or len(tasks) == 1):
        done = [t() for t in tasks]
    else:
        import joblib

        if place.scheduler is not None:
            with joblib.parallel_config(backend="dask"):
                done = joblib.Parallel(n_jobs=-1)(joblib.delayed(_run_one)(t.fn, t.args, t.kwargs) for t in tasks)
        else:
            n = min(len(tasks), (os.cpu_count() or 1) if place.jobs == -1 else place.jobs)
            done = joblib.Parallel(n_jobs=n)(joblib.delayed(_run_one)(t.fn, t.args, t.kwargs) for t in tasks)
    log = _LOG[0]
    if log is not None:
        entry = log.setdefault(label, {"tasks": 0, "seconds": []})
        entry["tasks"] += len(done)
        entry["seconds"] += [round(s, 2) for _, s in done]
    return [out for out, _ in done]
