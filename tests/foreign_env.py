"""The foreign-CPU mode: environment variables that make this machine round like another CPU.

``python tests/foreign_env.py`` prints them as ``NAME=value`` words for ``env``
(``make test-foreign`` runs the tests under them). Each one moves a library onto
another kernel path, as a student's laptop of another kind would:

* ``ATEN_CPU_CAPABILITY=default``: torch's scalar kernels instead of its AVX2 or
  AVX-512 ones (other summation orders in reductions, no fused multiply-add);
* ``OPENBLAS_CORETYPE``: an older core's BLAS kernels (Sandybridge: AVX without
  AVX2 or FMA, which every x86-64 CPU since 2011 runs; ARMV8 on arm64);
* ``NPY_DISABLE_CPU_FEATURES``: numpy's dispatched SIMD loops that this CPU has
  (numpy refuses to disable its baseline, so only the dispatched targets found
  here are listed).

It catches what exactness on one CPU hides, without a second machine. It is not
every CPU: Apple's and ARM's rounding may differ in other ways, which is why the
course compares by tolerances and statistics, not bits (README.md).
"""

from __future__ import annotations

import platform
import shlex
from pathlib import Path


def _cpu_flags() -> set:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("flags", "Features"):
            return set(value.split())
    return set()


def foreign_env() -> dict:
    """The foreign-CPU mode's variables for this machine: ``{name: value}``."""
    env = {"ATEN_CPU_CAPABILITY": "default"}
    machine = platform.machine().lower()
    if machine in ("x86_64", "amd64"):
        env["OPENBLAS_CORETYPE"] = "Sandybridge" if "avx" in _cpu_flags() else "Prescott"
    elif machine in ("aarch64", "arm64"):
        env["OPENBLAS_CORETYPE"] = "ARMV8"
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # pragma: no cover - numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    have = [t for t in __cpu_dispatch__ if __cpu_features__.get(t)]
    if have:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(have)
    return env


if __name__ == "__main__":
    print(" ".join(f"{k}={shlex.quote(v)}" for k, v in foreign_env().items()))
