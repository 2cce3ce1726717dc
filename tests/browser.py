"""Which Chromium the browser test drives, and how `make test` gets one.

In this order:

1. ``$CHROMIUM`` if set, else Debian's ``/usr/bin/chromium`` (or ``chromium`` on PATH);
2. (``--install``, as root on Debian, which is CI) ``apt-get install chromium``;
3. Playwright's own managed Chromium, if it is installed or
   ``python -m playwright install chromium`` can download it;
4. otherwise one sentence saying what to install. The browser test then fails
   with that sentence; it is never skipped.

``python tests/browser.py --install`` is ``make chromium``; without ``--install``
it only prints what it found.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

DEBIAN = "/usr/bin/chromium"
WHAT_TO_INSTALL = ("No Chromium for the browser test: install Debian's `chromium` package "
                   "(`sudo apt-get install chromium`), or let Playwright download its own "
                   "(`.venv/bin/python -m playwright install chromium`), or set CHROMIUM=/path/to/chromium.")


def system_chromium() -> str | None:
    """``$CHROMIUM``, Debian's chromium, or a chromium on PATH (None if none exists)."""
    if os.environ.get("CHROMIUM"):
        return os.environ["CHROMIUM"] if Path(os.environ["CHROMIUM"]).exists() else None
    if Path(DEBIAN).exists():
        return DEBIAN
    return shutil.which("chromium") or shutil.which("chromium-browser")


def playwright_chromium() -> str | None:
    """The path of Playwright's managed Chromium if it is installed (None otherwise)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    try:
        with sync_playwright() as p:
            path = p.chromium.executable_path
    except Exception:
        return None
    return path if path and Path(path).exists() else None


def find() -> tuple[str | None, str]:
    """``(executable or None for Playwright's own, how it was found)``; raises RuntimeError if none."""
    path = system_chromium()
    if path:
        return path, f"system Chromium {path}"
    path = playwright_chromium()
    if path:
        return None, f"Playwright's managed Chromium {path}"
    raise RuntimeError(WHAT_TO_INSTALL)


def _is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


def install(log=print) -> int:
    """Make sure a Chromium is there (see the module docstring); 0 if one is."""
    if system_chromium():
        log(f"browser: using {system_chromium()}")
        return 0
    if os.environ.get("CHROMIUM"):
        log(f"browser: CHROMIUM={os.environ['CHROMIUM']} does not exist. {WHAT_TO_INSTALL}")
        return 1
    if _is_root() and shutil.which("apt-get") and Path("/etc/debian_version").exists():
        log("browser: installing Debian's chromium with apt-get")
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        ok = subprocess.run(["apt-get", "update", "-qq"], env=env).returncode == 0 and subprocess.run(
            ["apt-get", "install", "-y", "-qq", "chromium"], env=env, stdout=subprocess.DEVNULL).returncode == 0
        if ok and system_chromium():
            log(f"browser: using {system_chromium()}")
            return 0
        log("browser: apt-get could not install chromium; trying Playwright's own browser")
    if playwright_chromium():
        log(f"browser: using Playwright's managed Chromium {playwright_chromium()}")
        return 0
    log("browser: downloading Playwright's managed Chromium (python -m playwright install chromium)")
    try:
        done = subprocess.run([sys.executable, "-m", "playwright", "install", "chromium"], timeout=600).returncode
    except subprocess.TimeoutExpired:
        done = 1
    if done == 0 and playwright_chromium():
        log(f"browser: using Playwright's managed Chromium {playwright_chromium()}")
        return 0
    log(f"browser: {WHAT_TO_INSTALL}")
    return 1


if __name__ == "__main__":
    if "--install" in sys.argv[1:]:
        sys.exit(install())
    try:
        print(find()[1])
    except RuntimeError as exc:
        print(exc)
        sys.exit(1)
