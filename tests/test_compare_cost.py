"""Lines of code and compute per decision."""

import pytest

from cartpole_course.compare import build_contestants, decision_time, lines_of_code


def test_lines_of_code_skip_blank_comment_and_docstring_lines(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""Module\ndocstring."""\n\n# a comment\nimport math  # trailing\n\n\ndef f(x):\n'
                 '    """Doc."""\n    return (x +\n            1)\n\n\nclass A:\n    y: int = 1\n    """Field doc."""\n')
    assert lines_of_code(f) == 6


def test_lines_of_code_of_a_package_file():
    assert 50 < lines_of_code("control/lqr.py") < 400
    with pytest.raises(FileNotFoundError):
        lines_of_code("no_such_file.py")


def test_decision_time_is_positive():
    (lqr,), _ = build_contestants(names=["LQR"])
    assert decision_time(lqr, repeats=3) > 0
