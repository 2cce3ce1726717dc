"""The prose helpers: a frozen verdict stops the build when the data disagrees; show_source shows the real code."""

import numpy as np
import pytest

from cartpole_course.chapters import prose
from cartpole_course.chapters.claims import verdict_words


def test_frozen_returns_the_value_when_the_text_is_right():
    assert prose.frozen("the tree meets the goal", np.bool_(True), True) is not None
    assert prose.frozen("the gap is outside", "outside", "outside") == "outside"
    assert prose.frozen("counts", (3, 1), (3, 1)) == (3, 1)


@pytest.mark.parametrize("value, expected", [(False, True), ("within", "outside"), ((3, 2), (3, 1))])
def test_frozen_stops_the_build_when_the_data_disagrees(value, expected):
    with pytest.raises(prose.ProseOutOfDate, match="the tree meets the goal: the text says"):
        prose.frozen("the tree meets the goal", value, expected)


def test_frozen_rejects_arrays_and_an_empty_statement():
    with pytest.raises(TypeError, match="single values"):
        prose.frozen("x", np.array([1, 2]), np.array([1, 2]))
    with pytest.raises(ValueError, match="statement"):
        prose.frozen("", True, True)


def test_a_frozen_verdict_fails_a_notebook_cell():
    # ProseOutOfDate is an AssertionError, so nbval and the build both report the cell as failed
    assert issubclass(prose.ProseOutOfDate, AssertionError)


def test_source_markdown_is_the_functions_own_text():
    import inspect

    block = prose.source_markdown(verdict_words)
    assert block.startswith("```python\ndef verdict_words(") and block.endswith("\n```")
    assert inspect.getsource(verdict_words).strip() in block


def test_source_markdown_refuses_what_is_not_code():
    with pytest.raises(TypeError, match="functions and classes"):
        prose.source_markdown(3)
    with pytest.raises(ValueError):
        prose.source_markdown()
def test_doctests():
    import doctest
    assert doctest.testmod(prose).failed == 0
