"""Where the stored studies are found (cartpole_course._results): the ``root`` argument, else
``$CARTPOLE_COURSE_RESULTS``, else ``results/`` next to the package (the repository's, or the handout's)."""

import json
from pathlib import Path

import numpy as np
import pytest

import cartpole_course
from cartpole_course import _results
from cartpole_course._results import ENV, RESULTS, UnknownStudy, load_results, results_root

STUDY = "sarsa_mountain_car"


def _store(root: Path, marker: str) -> Path:
    """A minimal stored study ``root/STUDY`` whose summary and array say which folder it is."""
    folder = root / STUDY
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"study": STUDY, "metrics": {"where": marker}}))
    np.savez(folder / "mountain_car.npz", where=np.array(marker))
    return root


def test_the_default_is_results_next_to_the_package(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    assert RESULTS == Path(cartpole_course.__file__).resolve().parents[1] / "results"
    assert results_root() == RESULTS


def test_the_environment_variable_beats_the_package(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV, str(tmp_path))
    assert results_root() == tmp_path


def test_the_argument_beats_the_environment_variable(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV, str(tmp_path / "from-env"))
    assert results_root(tmp_path / "given") == tmp_path / "given"
    assert results_root(str(tmp_path / "given")) == tmp_path / "given"


def test_an_empty_environment_variable_falls_back_to_the_package(monkeypatch):
    monkeypatch.setenv(ENV, "")
    assert results_root() == RESULTS


def test_load_results_reads_from_the_folder_the_resolver_chose(monkeypatch, tmp_path):
    given, env = _store(tmp_path / "given", "given"), _store(tmp_path / "env", "env")
    monkeypatch.setenv(ENV, str(env))
    assert load_results(STUDY, given).metrics["where"] == "given"
    assert str(load_results(STUDY, given).arrays("mountain_car")["where"]) == "given"
    assert load_results(STUDY).metrics["where"] == "env"
    assert load_results(STUDY).file("mountain_car.npz") == env / STUDY / "mountain_car.npz"
    monkeypatch.delenv(ENV)
    assert load_results(STUDY).path == RESULTS / STUDY


def test_the_front_door_serves_the_low_layer_loader():
    assert cartpole_course.load_results is _results.load_results


def test_a_study_that_is_not_stored_says_where_it_looked(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV, str(tmp_path))
    with pytest.raises(FileNotFoundError, match=rf"no stored results at {tmp_path / STUDY}.*{ENV}"):
        load_results(STUDY)


def test_an_unknown_study_is_refused_before_any_folder_is_read(tmp_path):
    with pytest.raises(UnknownStudy, match="unknown study 'sarsa_mountaincar'. Did you mean 'sarsa_mountain_car'"):
        load_results("sarsa_mountaincar", tmp_path / "nowhere")
