"""The plumbing of a training run: progress bars and torch's thread count.

Kept out of the algorithm files so that each of them reads as configuration,
network and loop.
"""

from __future__ import annotations

import contextlib
import os
import sys

__all__ = ["keep_freed_memory", "progress_bar", "progress_wanted", "torch_threads"]


def progress_wanted(progress) -> bool:
    """Whether to show a progress bar: ``True``/``False``, or ``None`` for automatic.

    Automatic means: in a terminal, or in a notebook that a Jupyter server runs,
    but not while a book build or nbval executes the notebook (their output is
    stored). The environment variable ``CARTPOLE_COURSE_PROGRESS=1`` (or ``0``)
    overrides the automatic choice.
    """
    if progress is not None:
        return bool(progress)
    env = os.environ.get("CARTPOLE_COURSE_PROGRESS")
    if env is not None:
        return env not in ("", "0", "false", "False")
    # a terminal, or a kernel that a Jupyter server started (not nbclient, as in a book build)
    return sys.stderr.isatty() or ("ipykernel" in sys.modules and "JPY_SESSION_NAME" in os.environ)


def progress_bar(total, progress, desc):
    """A tqdm bar (the notebook widget when ipywidgets is there), or None when not wanted.

    Parameters
    ----------
    total : int
        Steps of the bar (episodes, epochs, runs).
    progress : bool or None
        See :func:`progress_wanted`.
    desc : str
        The bar's label.
    """
    if not progress_wanted(progress):
        return None
    if _in_kernel():
        try:
            import ipywidgets  # noqa: F401
            from tqdm.notebook import tqdm
        except ImportError:
            from tqdm import tqdm
    else:
        from tqdm import tqdm
    return tqdm(total=total, desc=desc)


def _in_kernel() -> bool:
    """Whether this code runs in a Jupyter kernel (not merely in a process that imported ipykernel)."""
    if "ipykernel" not in sys.modules:
        return False
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover
        return False
    return getattr(get_ipython(), "kernel", None) is not None


@contextlib.contextmanager
def torch_threads(n):
    """Run a block with ``n`` torch threads (None: leave the count as it is).

    The course's networks are tiny: one thread is fastest on a busy laptop, and
    results do not depend on how many cores the machine has.
    """
    import torch

    old = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


_KEPT = None


def keep_freed_memory() -> bool:
    """Ask the C allocator to keep freed memory for reuse instead of returning it to the system (glibc only).

    An epoch update of the blog's actor-critic makes tensors of ~10^5 rows that
    glibc allocates with ``mmap`` and unmaps on free, so every new tensor pays
    the kernel's page faults again (about a fifth of the update's time,
    ``benchmarks/bench_actor_critic.py``). Raising glibc's ``mmap`` and trim
    thresholds (``mallopt``) keeps the pages in the process instead. It changes
    where memory comes from, never a value: the results are the same to the
    bit. The process keeps its peak heap (a few hundred MB at the blog's size)
    until it exits. Elsewhere than glibc (macOS, Windows, musl) this does
    nothing and returns False. Called once per process; later calls only
    report.
    """
    global _KEPT
    if _KEPT is not None:
        return _KEPT
    _KEPT = False
    if os.environ.get("CARTPOLE_COURSE_KEEP_MEMORY", "1") in ("0", "false", "False"):
        return _KEPT
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return _KEPT
    M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    ok = (mallopt(M_MMAP_THRESHOLD, 1 << 30) == 1 and mallopt(M_TRIM_THRESHOLD, 2 ** 31 - 1) == 1
          and mallopt(M_TOP_PAD, 64 << 20) == 1)
    _KEPT = bool(ok)
    return _KEPT
