"""`make test` runs pytest on 2 workers with ``--dist loadgroup``: the tests of one
``xdist_group`` (the grading tests, the browser tests) must share one worker, so
that their session fixtures (a graded class, every page loaded in Chromium) are
built once per run, not once per worker.

pytest-xdist 3.8.0 under pytest 9.2 silently ignored the groups (it renamed
``item._nodeid``, which pytest 9 no longer reads), and every grading and browser
fixture was built twice. This test runs a small suite the same way and checks
that a group stays on one worker.
"""

import os
import subprocess
import sys
import textwrap

SUITE = textwrap.dedent('''
    import os
    import pytest

    @pytest.fixture(scope="session")
    def built():
        with open(os.environ["GROUP_LOG"], "a") as f:
            f.write(f"fixture {os.getpid()}\\n")
        return os.getpid()

    @pytest.mark.parametrize("i", range(8))
    @pytest.mark.xdist_group("grading")
    def test_grouped(built, i):
        with open(os.environ["GROUP_LOG"], "a") as f:
            f.write(f"test {os.getpid()}\\n")

    @pytest.mark.parametrize("i", range(16))
    def test_free(i):
        pass
''')


def test_an_xdist_group_runs_on_one_worker_and_builds_its_fixture_once(tmp_path):
    (tmp_path / "test_suite.py").write_text(SUITE)
    log = tmp_path / "log.txt"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadgroup",
                           "-p", "no:cacheprovider", "-o", "addopts=", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env={**os.environ, "GROUP_LOG": str(log)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = log.read_text().split()
    workers = {lines[i + 1] for i in range(0, len(lines), 2) if lines[i] == "test"}
    fixtures = [lines[i + 1] for i in range(0, len(lines), 2) if lines[i] == "fixture"]
    assert len(workers) == 1, f"the group ran on {len(workers)} workers"
    assert len(fixtures) == 1, f"its session fixture was built {len(fixtures)} times"
