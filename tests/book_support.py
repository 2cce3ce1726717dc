"""What the tests of the built book share: where it is, its table of contents, and skipping."""

import os
from pathlib import Path

import pytest

from cartpole_course import prebuild

ROOT = Path(__file__).resolve().parents[1]
ON_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def missing(what: str):
    """Fail on CI (where `make test` provides everything), skip elsewhere."""
    if ON_CI:
        pytest.fail(what)
    pytest.skip(what)


def toc_files() -> list[str]:
    """Every file of _toc.yml (without suffix), root first."""
    return prebuild.toc_files(ROOT)
