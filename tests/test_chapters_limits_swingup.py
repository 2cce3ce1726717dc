"""The small verdict rules of the limits and swing-up chapters (their doctests, and a case each that fails)."""

import doctest

import pytest

from cartpole_course.chapters import limits, swingup


@pytest.mark.parametrize("module", [limits, swingup], ids=["limits", "swingup"])
def test_doctests(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
