"""The contract every exercise checker keeps, as tests a test module adopts.

A checker test module lists its cases::

    CASES = [(checker_name, exercise, right_answer, [(wrong_answer, fragment), ...]), ...]

and takes the four contract tests with::

    globals().update(checker_contract(my_checks_module, CASES))

They prove that the module exports exactly these checkers through
``cartpole_course.checks``, that a right answer passes with the course's own answers blocked (printing "✓ Exercise N.M
passed." once), that each wrong answer fails with a CheckFailed naming the
exercise, carrying a hint and the expected fragment, and that a stub still
raising NotImplementedError is reported as not attempted.
"""

import contextlib

import pytest

from cartpole_course import checks
from cartpole_course.checks import CheckFailed, NotAttempted


@contextlib.contextmanager
def answers_blocked():
    """Blocking on (see cartpole_course/checks/_block.py), as while grading."""
    before = checks.blocking_enabled()
    checks.set_blocking(True)
    try:
        yield
    finally:
        checks.set_blocking(before)


def stub(message):
    """A student's function before the exercise is done."""
    def fn(*args, **kwargs):
        raise NotImplementedError(message)
    return fn


def checker_contract(module, cases):
    ids = [c[0] for c in cases]

    def test_all_lists_the_checkers():
        assert sorted(module.__all__) == sorted(name for name, *_ in cases)
        for name, *_ in cases:
            assert getattr(checks, name) is getattr(module, name)

    @pytest.mark.parametrize("name, ex, good, wrongs", cases, ids=ids)
    def test_correct_answer_passes(name, ex, good, wrongs, capsys):
        with answers_blocked():  # as when grading: a right answer never needs the course's own
            assert getattr(checks, name)(good) is None  # printed once, not also returned
        assert capsys.readouterr().out.startswith(f"✓ Exercise {ex} passed.")

    @pytest.mark.parametrize(
        "name, ex, wrong, fragment",
        [(name, ex, w, frag) for name, ex, _, wrongs in cases for w, frag in wrongs],
        ids=[f"{name}-{w.__name__}" for name, _, _, wrongs in cases for w, _ in wrongs],
    )
    def test_wrong_answer_fails_with_a_useful_message(name, ex, wrong, fragment):
        with pytest.raises(CheckFailed, match=f"Exercise {ex}") as info:
            getattr(checks, name)(wrong)
        assert not isinstance(info.value, NotAttempted)
        assert fragment in str(info.value), str(info.value)
        assert "Hint" in str(info.value)

    @pytest.mark.parametrize("name, ex, good, wrongs", cases, ids=ids)
    def test_stub_is_not_attempted(name, ex, good, wrongs):
        with pytest.raises(NotAttempted, match=f"Exercise {ex}"):
            getattr(checks, name)(stub(f"Exercise {ex}: write it"))

    return {f.__name__: f for f in (test_all_lists_the_checkers, test_correct_answer_passes,
                                    test_wrong_answer_fails_with_a_useful_message,
                                    test_stub_is_not_attempted)}
