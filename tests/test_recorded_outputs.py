"""The record that lets `make test` run an unchanged chapter once (tests/recorded_outputs.py)."""

import json

import nbformat
import pytest

import recorded_outputs as ro


def _nb(*outputs):
    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("x")
    cell.outputs = [nbformat.from_dict(o) for o in outputs]
    nb.cells = [nbformat.v4.new_markdown_cell("# t"), cell]
    return nb


def _stream(text):
    return {"output_type": "stream", "name": "stdout", "text": text}


def _display(data):
    return {"output_type": "display_data", "data": data, "metadata": {}}


def test_the_digest_ignores_what_nbval_ignores():
    a = ro.outputs_digest(_nb(_stream("<Figure size 640x480 with 1 Axes> at 0x7f00deadbeef\n"),
                              _display({"text/plain": "1", "image/png": "AAAA"})))
    b = ro.outputs_digest(_nb(_stream("<Figure size 800x600 with 2 Axes> at 0x7f11cafe0123\n"),
                              _display({"text/plain": "1", "image/png": "BBBB"})))
    assert a == b


@pytest.mark.parametrize("other", [
    _stream("K = [1.0001]\n"),
    _display({"text/plain": "K = [1.0]", "text/html": "<b>x</b>"}),
    {"output_type": "error", "ename": "ValueError", "evalue": "bad", "traceback": []},
])
def test_the_digest_sees_every_compared_difference(other):
    assert ro.outputs_digest(_nb(_stream("K = [1.0]\n"))) != ro.outputs_digest(_nb(other))


def test_streams_are_coalesced_as_nbval_does():
    """Printed text arrives in chunks whose split and place among the displays depend on timing."""
    glue = _display({"application/papermill.record/text/plain": "0.25"})
    one = ro.outputs_digest(_nb(_stream("a\nb\n"), glue))
    assert one == ro.outputs_digest(_nb(_stream("a\n"), glue, _stream("b\n")))
    assert one != ro.outputs_digest(_nb(_stream("a\n"), glue, _stream("c\n")))


def test_a_cell_nbval_ignores_is_ignored():
    a, b = _nb(_stream("took 0.08 s\n")), _nb(_stream("took 0.31 s here\n"))
    assert ro.outputs_digest(a) != ro.outputs_digest(b)
    for nb in (a, b):
        nb.cells[1].metadata["tags"] = ["nbval-ignore-output"]
    assert ro.outputs_digest(a) == ro.outputs_digest(b)


def test_glued_values_are_compared():
    glue = {"application/papermill.record/text/plain": "0.25"}
    assert ro.outputs_digest(_nb(_display(glue))) != ro.outputs_digest(
        _nb(_display({"application/papermill.record/text/plain": "0.26"})))


def test_same_as_recorded_needs_equal_inputs_and_outputs(tmp_path, monkeypatch):
    src = ro.ROOT / "book" / "intro.md"
    nb = _nb(_stream("hello\n"))
    key = src.relative_to(ro.ROOT).as_posix()
    good = {key: {"inputs": ro.inputs_digest(src), "outputs": ro.outputs_digest(nb), "run": "2026-01-01T00:00:00"}}
    second = "2026-01-02T00:00:00"  # another execution than the recorded one
    assert ro.same_as_recorded(src, nb, good, run=second) == (True, "same inputs and outputs as the recorded run")
    assert ro.same_as_recorded(src, _nb(_stream("bye\n")), good, run=second)[0] is False
    stale = {key: {**good[key], "inputs": "0" * 64}}
    assert ro.same_as_recorded(src, nb, stale, run=second) == (False, "its inputs changed since the recorded run")
    assert ro.same_as_recorded(src, nb, {}, run=second)[0] is False
    # the recorded execution itself is not a second run; nor is an execution the build cannot name
    assert ro.same_as_recorded(src, nb, good, run=good[key]["run"])[0] is False
    assert ro.same_as_recorded(src, nb, good, run=None)[0] is False


def test_the_inputs_digest_follows_the_chapter_and_the_package(tmp_path, monkeypatch):
    src = ro.ROOT / "book" / "intro.md"
    before = ro.inputs_digest(src)
    assert ro.inputs_digest(ro.ROOT / "book" / "lqr.md") != before
    monkeypatch.setattr(ro, "_SHARED", "another package")
    assert ro.inputs_digest(src) != before
    files = {p.relative_to(ro.ROOT).parts[0] for p in ro._shared_files()}
    assert {"cartpole_course", "results", "requirements.txt", "_config.yml"} <= files


def test_the_record_file_is_well_formed():
    record = ro.load_record()
    for chapter, entry in record.items():
        assert (ro.ROOT / chapter).exists(), f"the record names {chapter}, which is not a chapter any more"
        assert set(entry) == {"inputs", "outputs", "run"}
        assert len(entry["inputs"]) == len(entry["outputs"]) == 64
    json.dumps(record)
