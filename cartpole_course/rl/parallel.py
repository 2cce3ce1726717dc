"""Many seeds on many cores (or machines): joblib over :func:`~cartpole_course.rl.train_batched`.

:func:`train_parallel` splits the seeds into chunks and trains each chunk with
:func:`~cartpole_course.rl.train_batched` in a joblib worker. Because a seed's
run does not depend on which other seeds share its batch, the result is the
same whatever the number of jobs, the chunking or the backend, and equal to
``train_batched(config, seeds)`` (``tests/test_rl_parallel.py``).

On one machine the default (joblib's ``loky`` process pool) uses every core.
To use a cluster, choose joblib's backend around the call. Dask is pinned as a
test dependency of the course, and ``tests/test_rl_cluster.py`` runs exactly
this on a local two-worker cluster and checks that the results equal those of
one process:

Dask::

    from dask.distributed import Client
    from joblib import parallel_config
    client = Client("tcp://scheduler-address:8786")   # or Client(LocalCluster()) on one machine
    with parallel_config(backend="dask"):
        result = train_parallel(config, seeds=range(300))

Ray (``pip install ray``; not installed by the course, and not tested)::

    import ray
    from joblib import parallel_config
    from ray.util.joblib import register_ray
    ray.init(address="auto")
    register_ray()
    with parallel_config(backend="ray"):
        result = train_parallel(config, seeds=range(300))

With such a backend, ``n_jobs=-1`` means every worker of the cluster; pass
``seeds_per_job`` to choose the chunk size (a chunk of S seeds costs about as
much wall time as one seed, see :mod:`cartpole_course.rl.batched`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import joblib

from .._validate import integer
from .batched import BatchedResult, check_seeds, train_batched
from .reinforce import ReinforceConfig
from .runtime import progress_bar

__all__ = ["train_parallel"]


def _train_chunk(config, seeds):
    return train_batched(config, seeds)


def train_parallel(config: ReinforceConfig | None = None, seeds=(0,), *, n_jobs: int = -1,
                   seeds_per_job: int | None = None, backend: str | None = None, **overrides) -> BatchedResult:
    """Train one REINFORCE run per seed, chunks of seeds in parallel joblib workers.

    Parameters
    ----------
    config : ReinforceConfig, optional
    seeds : sequence of int
        Distinct non-negative seeds, at least one.
    n_jobs : int
        joblib's ``n_jobs`` (-1: every core, or every worker of a cluster backend).
    seeds_per_job : int, optional
        Seeds per chunk; default: the seeds spread evenly over the jobs.
    backend : str, optional
        joblib backend ("loky", "threading", "dask", "ray", ...). None: the one
        chosen by an enclosing ``joblib.parallel_config`` (default loky).
    **overrides
        Fields of ``config`` to change.

    Returns
    -------
    BatchedResult
        Seeds in the order given; ``seconds`` is the wall time of the whole call.
    """
    seeds = check_seeds(seeds)
    cfg = replace(config or ReinforceConfig(), **overrides)
    n_jobs = integer(n_jobs, "n_jobs", exclude=(0,), what="a non-zero integer (-1: all cores)")
    if seeds_per_job is None:
        workers = joblib.cpu_count() if n_jobs < 0 else n_jobs
        seeds_per_job = math.ceil(len(seeds) / max(1, min(workers, len(seeds))))
    else:
        seeds_per_job = integer(seeds_per_job, "seeds_per_job", 1)
    chunks = [seeds[i: i + seeds_per_job] for i in range(0, len(seeds), seeds_per_job)]
    worker_cfg = replace(cfg, progress=False)  # workers are quiet; the bar counts finished chunks
    bar = progress_bar(len(chunks), cfg.progress, f"REINFORCE x {len(seeds)} seeds, {len(chunks)} jobs")
    start = time.perf_counter()
    parallel = joblib.Parallel(n_jobs=n_jobs, backend=backend, return_as="generator")
    parts = []
    for part in parallel(joblib.delayed(_train_chunk)(worker_cfg, chunk) for chunk in chunks):
        parts.append(part)
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    return replace(BatchedResult.concat(parts, seconds=time.perf_counter() - start), config=cfg)
