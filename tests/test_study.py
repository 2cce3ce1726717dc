"""The study layer: one Budget type, the registry, run_study's provenance, StoredStudy, Check."""

import dataclasses
import json

import numpy as np
import pytest

from cartpole_course.studies import Budget, Check, StoredStudy, get_study, jsonable, run_study, studies
from cartpole_course.studies import _study


@dataclasses.dataclass(frozen=True, kw_only=True)
class _ToyBudget(Budget):
    limits: tuple = _study.size("ints")
    rate: float = _study.size("number", least=0)
    build: dict = _study.size("options", default=None)


def test_budget_fields_typed_sizes_and_errors():
    b = _ToyBudget(3, 100, 500, test_episodes=10, limits=[200, 500], rate=0.5)
    assert b["seeds"] == 3 and b.limits == (200, 500) and b["limits"] == (200, 500) and b.test_steps is None
    assert _ToyBudget.study_fields() == ("limits", "rate", "build")
    assert b.replace(episodes=7, rate=1).as_dict() == {"seeds": 3, "episodes": 7, "max_episode_steps": 500,
                                                       "test_episodes": 10, "limits": [200, 500], "rate": 1.0}
    assert _ToyBudget.from_dict(b.as_dict()) == b  # what summary.json records reads back as the same budget
    assert "3 runs × 100 episodes of at most 500 steps, tested on 10 episodes per run; limits [200, 500]" in b.describe()
    with pytest.raises(KeyError, match="no size 'gamma'"):
        b["gamma"]
    with pytest.raises(TypeError, match="has no size 'alphas'"):
        b.replace(alphas=[0.1])  # typed: a size the study does not declare is refused, not stored
    with pytest.raises(ValueError, match="has no size 'alphas'"):
        _ToyBudget.from_dict({**b.as_dict(), "alphas": [0.1]})
    with pytest.raises(TypeError):
        _ToyBudget(3, rate=0.5)  # a declared size without a default must be given
    for bad in ({"seeds": 0}, {"seeds": 2, "episodes": 1.5}, {"seeds": True}):
        with pytest.raises(ValueError, match="must be an integer >= 1"):
            Budget(**bad)
    for bad, message in (({"limits": [200, 0]}, r"limits\[1\] must be an integer >= 1"),
                         ({"limits": 5}, "limits must be a sequence"), ({"rate": -1}, "rate must be a number >= 0"),
                         ({"build": [1]}, "build must be a mapping")):
        with pytest.raises(ValueError, match=message):
            _ToyBudget(**{"seeds": 1, "limits": [1], "rate": 0.1, **bad})
    with pytest.raises(ValueError, match="size kind must be one of"):
        _study.size("matrix")


def test_every_stored_budget_reads_back_as_its_studys_type():
    for name, spec in studies().items():
        assert type(spec.book) is type(spec.full), name
        stored = _study.load_results(name)
        assert stored.budget == spec.full, name  # the stored summary's sizes are the full budget's, typed


def test_every_study_is_registered_once_with_two_budgets_and_a_check():
    found = studies()
    assert {"baseline", "variance", "learning_rate", "balance", "oscillation", "biased", "slide",
            "slide_relu"} <= set(found)
    for name, spec in found.items():
        assert spec.name == name and spec.description and spec.chapter.startswith("ch-")
        assert isinstance(spec.book, Budget) and isinstance(spec.full, Budget)
        assert spec.verify is not None, f"study {name} has no verify"
    with pytest.raises(ValueError, match="unknown study 'nope'. Known studies: "):
        get_study("nope")
    with pytest.raises(ValueError, match="size must be 'book' or 'full'"):
        get_study("baseline").budget("huge")


def _toy(budget, out):
    """A toy study: writes an array and returns its metrics."""
    x = np.arange(budget.seeds) * 2
    np.savez_compressed(out / "toy.npz", x=x)
    return {"config": {"a": np.float64(1.5)}, "seeds": list(range(budget.seeds)), "metrics": {"sum": x.sum()}}


@pytest.fixture
def toy_study(monkeypatch):
    spec = _study.Study("toy", _toy, Budget(3), Budget(5), "ch-rl", "a toy",
                        verify=lambda s: [Check("x", s.arrays("toy")["x"], np.arange(s.budget.seeds) * 2)])
    monkeypatch.setitem(_study._REGISTRY, "toy", spec)
    return spec


def test_run_study_writes_provenance_and_reads_back(toy_study, tmp_path):
    (tmp_path / "stale.npz").write_bytes(b"old")  # emptied first: nothing stale survives
    summary = run_study("toy", "full", tmp_path, command="python -m cartpole_course.studies toy --full")
    assert not (tmp_path / "stale.npz").exists()
    data = json.loads((tmp_path / "summary.json").read_text())
    for key in ("study", "command", "package", "date", "machine", "wall_seconds", "budget", "config", "seeds",
                "metrics"):
        assert key in data, key
    assert data["package"]["commit"] and len(data["package"]["commit"]) == 40
    assert set(data["machine"]) >= {"cores", "python", "numpy", "torch"}
    assert data["budget"] == {"seeds": 5} and data["metrics"] == {"sum": 20} and data["config"] == {"a": 1.5}
    assert summary["metrics"]["sum"] == 20
    stored = StoredStudy(tmp_path)
    assert stored.budget == Budget(5) and stored.metrics == {"sum": 20}
    assert "python -m cartpole_course.studies toy --full" in stored.provenance()
    assert [c.ok for c in stored.verify()] == [True, True]  # the digests, then the study's own check
    with pytest.raises(FileNotFoundError, match="stored no nope.npz; it has \\['toy'\\]"):
        stored.arrays("nope")


def test_a_run_must_return_metrics(monkeypatch, tmp_path):
    spec = _study.Study("bad", lambda b, out: {"config": {}}, Budget(1), Budget(1), "ch-rl", "bad")
    monkeypatch.setitem(_study._REGISTRY, "bad", spec)
    with pytest.raises(TypeError, match="must return a dict with 'metrics'"):
        run_study("bad", "book", tmp_path)


def test_missing_results_say_which_command_makes_them(tmp_path):
    with pytest.raises(FileNotFoundError, match="python -m cartpole_course.studies nothing --full"):
        StoredStudy(tmp_path / "nothing")


def test_check_exact_and_tolerant():
    assert Check("a", [1.0, 2.0], [1.0, 2.0]).ok
    assert not Check("a", [1.0, 2.0], [1.0, 2.0 + 1e-12]).ok
    assert Check.close("a", [1.0, 2.0], [1.0, 2.0 + 1e-12], rtol=1e-9, why="rounding").ok
    assert not Check.close("a", [1.0, 2.0], [1.0, 2.0 + 1e-6], rtol=1e-9, why="rounding").ok
    assert Check.close("a", [0.0], [1e-10], atol=1e-9, why="rounding").ok
    assert not Check("a", [1.0], [1.0, 2.0]).ok
    assert "DIFFERS (exactly; 1 of 1 entries differ" in str(Check("a", [1], [2]))
    assert "within rtol 1e-09" in str(Check.close("a", [1.0], [1.0], rtol=1e-9, why="x"))


def test_check_bounds_for_statistics():
    assert Check.within("mean", 0.5, 0.4, 0.6, why="a statistic").ok
    assert not Check.within("mean", 0.7, 0.4, 0.6, why="a statistic").ok
    assert not Check.within("mean", float("nan"), 0.4, 0.6, why="a statistic").ok
    assert "allowed [0.4, 0.6]" in str(Check.within("mean", 0.7, 0.4, 0.6, why="a statistic"))


def test_a_tolerance_must_say_why():
    with pytest.raises(ValueError, match="must say why"):
        Check.close("a", [1.0], [1.0], rtol=1e-9, why="")
    with pytest.raises(ValueError, match="needs rtol or atol"):
        Check.close("a", [1.0], [1.0], why="because")
    with pytest.raises(ValueError, match="Check.rtol must be a number >= 0"):
        Check("a", [1.0], [1.0], rtol=-1.0, why="x")
    with pytest.raises(ValueError, match="Check.kind must be one of"):
        Check("a", [1.0], [1.0], kind="roughly")


def test_run_study_seals_its_files(toy_study, tmp_path):
    run_study("toy", "full", tmp_path, command="python -m cartpole_course.studies toy --full")
    stored = StoredStudy(tmp_path)
    assert stored.integrity_problems() == []
    assert set(stored.summary["integrity"]["files"]) == {"toy.npz"}
    assert stored.summary["machine"]["cpu"]["vector_extensions"] is not None
    assert "blas" in stored.summary["machine"] and "torch_cpu_capability" in stored.summary["machine"]
    # a number edited in summary.json is found
    data = json.loads((tmp_path / "summary.json").read_text())
    data["metrics"]["sum"] = 21
    (tmp_path / "summary.json").write_text(json.dumps(data))
    assert any("summary.json: its content differs" in p for p in StoredStudy(tmp_path).integrity_problems())
    assert not StoredStudy(tmp_path).verify()[0].ok
    with pytest.raises(_study.StaleResults, match="does not agree with the package now"):
        StoredStudy(tmp_path).verified()


def test_seal_stored_refuses_a_sealed_study(toy_study, tmp_path, monkeypatch):
    run_study("toy", "full", tmp_path / "toy")
    with pytest.raises(ValueError, match="sealed already"):
        _study.seal_stored("toy", tmp_path)
    data = json.loads((tmp_path / "toy" / "summary.json").read_text())
    del data["integrity"]
    (tmp_path / "toy" / "summary.json").write_text(json.dumps(data))
    assert "holds no integrity digests" in StoredStudy(tmp_path / "toy").integrity_problems()[0]
    sealed = _study.seal_stored("toy", tmp_path)
    assert sealed["integrity"]["sealed_later"]["command"].endswith("toy --seal")
    assert StoredStudy(tmp_path / "toy").integrity_problems() == []


def test_jsonable():
    out = jsonable({"a": np.float32(1.5), "b": np.arange(3), "c": float("nan"), 1: (np.int64(2),),
                    "d": dataclasses.make_dataclass("D", [("x", int)])(3)})
    assert out == {"a": 1.5, "b": [0, 1, 2], "c": None, "1": [2], "d": {"x": 3}}
    json.dumps(out, allow_nan=False)


def test_command_line_lists_and_rejects(capsys):
    from cartpole_course.studies.__main__ import main

    assert main(["--list"]) == 0
    out = capsys.readouterr().out
    assert "variance" in out and "full:" in out and "book:" in out
    with pytest.raises(SystemExit):
        main(["nope"])


def test_an_unknown_study_is_named_before_the_studies_are_imported():
    import subprocess
    import sys

    code = ("import sys\nfrom cartpole_course.studies.__main__ import main\n"
            "try:\n    main(['no_such_study'])\nexcept SystemExit:\n    pass\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "unknown study 'no_such_study'" in out.stderr and "Known studies: ac_ablation" in out.stderr
    assert out.stdout.strip() == "False"


def test_load_results_names_an_unknown_study():
    from cartpole_course.studies import UnknownStudy, load_results

    with pytest.raises(UnknownStudy, match="unknown study 'no_such_study'.*Known studies: .*variance"):
        load_results("no_such_study")
    with pytest.raises(ValueError, match="Did you mean 'variance'"):
        load_results("varience")


def test_the_cheap_name_list_is_the_registry():
    from cartpole_course._results import STUDY_NAMES

    assert sorted(STUDY_NAMES) == sorted(studies())
