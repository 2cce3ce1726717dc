"""What the tests of the built book share: where it is, its table of contents, and skipping."""

import os
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ON_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def missing(what: str):
    """Fail on CI (where `make test` provides everything), skip elsewhere."""
    if ON_CI:
        pytest.fail(what)
    pytest.skip(what)


def toc_files() -> list[str]:
    """Every file of _toc.yml (without suffix), root first."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text(encoding="utf-8"))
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
