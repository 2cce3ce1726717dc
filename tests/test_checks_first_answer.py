"""Predictions count on the first answer (checks/_first.py)."""

import json

import numpy as np
import pytest

from cartpole_course.checks import _first


class FakeShell:
    """Stands for the Jupyter kernel that a notebook's check runs in."""


@pytest.fixture(autouse=True)
def fresh(monkeypatch):
    monkeypatch.delenv("JPY_SESSION_NAME", raising=False)
    _first.forget()
    yield
    _first.forget()


@pytest.fixture
def shown(monkeypatch):
    import IPython
    import IPython.display

    out = []
    monkeypatch.setattr(IPython, "get_ipython", lambda: FakeShell())
    monkeypatch.setattr(IPython.display, "display", lambda obj, raw, metadata: out.append((obj, metadata)))
    return out


def test_outside_a_kernel_nothing_is_recorded():
    assert _first.first_answer("9.9", [True]) == ([True], False)
    assert _first.first_answer("9.9", [False]) == ([False], False)


def test_the_first_answer_is_kept_and_a_change_is_flagged(shown):
    assert _first.first_answer("9.9", {"a": True, "b": np.bool_(False)}) == ({"a": True, "b": False}, False)
    assert _first.first_answer("9.9", {"a": True, "b": False}) == ({"a": True, "b": False}, False)  # the same again
    assert _first.first_answer("9.9", {"a": False, "b": False}) == ({"a": True, "b": False}, True)
    assert _first.first_answer("9.8", np.array([1, 2])) == ([1, 2], False)  # another exercise: its own record


def test_recorded_answers_are_read_from_a_notebook():
    nb = {"cells": [
        {"cell_type": "markdown", "source": "x"},
        {"cell_type": "code", "outputs": [
            {"output_type": "display_data", "data": {"text/plain": "recorded"},
             "metadata": {_first.KEY: {"exercise": "7.4", "answer": [True, False]}}},
            {"output_type": "display_data", "data": {"text/plain": "again"},
             "metadata": {_first.KEY: {"exercise": "7.4", "answer": [False, False]}}}]},
        {"cell_type": "code", "outputs": [{"output_type": "stream", "name": "stdout", "text": "hi"}]}]}
    assert _first.recorded_in(nb) == {"7.4": [True, False]}  # the first record wins


def test_a_restarted_kernel_reads_the_saved_notebook(tmp_path, monkeypatch, shown):
    path = tmp_path / "lqr_trees.ipynb"
    path.write_text(json.dumps({"cells": [{"cell_type": "code", "outputs": [
        {"output_type": "display_data", "data": {}, "metadata": {_first.KEY: {"exercise": "7.4",
                                                                              "answer": [True]}}}]}]}))
    monkeypatch.setenv("JPY_SESSION_NAME", str(path))
    assert _first.first_answer("7.4", [False]) == ([True], True)


def test_the_grader_hands_its_record_to_the_kernel():
    _first.first_answer("12.3", {"x": True})
    _first.use_recorded({"12.3": {"x": False}})
    assert _first.first_answer("12.3", {"x": True}) == ({"x": False}, True)
    _first.use_recorded({})
    assert _first.first_answer("12.3", {"x": True}) == ({"x": True}, False)


def test_the_record_is_an_output_of_the_check_cell(shown):
    _first.first_answer("7.4", (True, False))
    assert shown and shown[0][1] == {_first.KEY: {"exercise": "7.4", "answer": [True, False]}}
    assert "first answer is recorded" in shown[0][0]["text/plain"]
    _first.first_answer("7.4", (True, True))
    assert len(shown) == 1  # recorded once


def test_the_grader_judges_the_recorded_first_answer(monkeypatch, capsys):
    """A student who predicted wrong, saw the check fail and typed the right answer is graded on the first."""
    from cartpole_course import checks, grade
    from cartpole_course.checks import CheckFailed
    from cartpole_course.checks import value_based as vb

    right = dict(vb.DIAGNOSIS)
    wrong = {"A": right["B"], "B": right["A"], "C": right["C"]}
    monkeypatch.setenv("MPLBACKEND", "Agg")
    before = checks.blocking_enabled()
    try:
        grade.kernel_setup(["diagnose_report004"], first_answers={"9.5": wrong})
        with pytest.raises(CheckFailed, match="Exercise 9.5: your diagnosis does not match"):
            checks.diagnose_report004(lambda: right)
        assert "9.5 was already answered" in capsys.readouterr().out
        grade.kernel_setup(["diagnose_report004"], first_answers={"9.5": right})
        checks.diagnose_report004(lambda: wrong)  # the first answer was right: a later slip costs nothing
        grade.kernel_setup(["diagnose_report004"], first_answers={})
        checks.diagnose_report004(lambda: right)  # nothing recorded: the answer is judged as given
    finally:
        checks.set_blocking(before)


def test_the_grading_notebook_carries_the_recorded_answers():
    import nbformat

    from cartpole_course import grade

    sources = grade.load_sources(_first_root() / "exercises")
    source = sources["value_based"]
    student = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("x = 1")
    cell.outputs = [nbformat.from_dict({"output_type": "display_data", "data": {"text/plain": "recorded"},
                                        "metadata": {_first.KEY: {"exercise": "9.5", "answer": {"A": "base"}}}})]
    student.cells = [cell]
    nb, _, _ = grade.grading_notebook(student, source)
    assert "first_answers={'9.5': {'A': 'base'}}" in nb.cells[0].source


def _first_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[1]
