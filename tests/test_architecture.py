"""The house plan holds: the layers of .importlinter, no import cycle, and short import chains.

The package is split by part (cartpole_course/__init__.py draws the plan). These tests read the
imports statically (grimp, import-linter's graph library: every ``import`` and ``from ... import``
of the package, at module level or inside a function), so a lazy import counts as much as any.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("cartpole_course")


def _edges(graph) -> dict:
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def strongly_connected(edges: dict) -> list:
    """Tarjan's algorithm: the groups of modules that import each other (directly or through others)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        work = [(v, iter(sorted(edges.get(v, ()))))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            node, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    break
                if w in on:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    group = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        group.append(w)
                        if w == node:
                            break
                    if len(group) > 1:
                        out.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_the_layers_contract_holds():
    """`lint-imports` with .importlinter: a part imports only the parts below it."""
    lint = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run([str(lint), "--config", str(ROOT / ".importlinter")], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and "0 broken" in out.stdout, out.stdout[-4000:] + out.stderr[-2000:]


def test_no_module_imports_one_that_imports_it_back(graph):
    """No import cycle between modules, direct or through others (a package's __init__ re-exporting its
    own submodules is not a cycle of modules: only submodule-to-submodule edges are followed)."""
    edges = _edges(graph)
    packages = {m for m in graph.modules if any(o.startswith(m + ".") for o in graph.modules)}
    edges = {m: {d for d in ds if d not in packages or not m.startswith(d + ".")} for m, ds in edges.items()}
    cycles = strongly_connected(edges)
    assert not cycles, f"import cycles: {cycles}"


def _longest_chain(edges: dict, start: str, goal: str) -> list:
    from functools import lru_cache

    @lru_cache(maxsize=None)
    def longest(m):
        if m == goal:
            return (goal,)
        best = ()
        for d in edges.get(m, ()):
            tail = longest(d)
            if tail and len(tail) + 1 > len(best):
                best = (m, *tail)
        return best

    return list(longest(start))


def test_import_chains_from_the_front_door_to_params_are_short(graph):
    """No chain of imports from the package down to params is longer than 8 modules."""
    edges = _edges(graph)
    chain = _longest_chain(edges, "cartpole_course", "cartpole_course.params")
    assert chain and len(chain) <= 8, f"{len(chain)} modules: {' -> '.join(chain)}"
