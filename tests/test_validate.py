"""The package's one integer check and one positive-number check (``cartpole_course._validate``).

Each call site of the package relies on these: which values pass, what comes back,
which exception a refusal raises and what its message says. The two wordings: one
error for both failures, stating the whole requirement ("n must be an integer >= 1,
got 0"), or a TypeError for the type and a ValueError naming only the bound
("steps must be >= 1, got 0").
"""

import math
from fractions import Fraction

import numpy as np
import pytest

from cartpole_course._validate import integer, positive_dt, positive_int, positive_real


# ------------------------------------------------------------------ integer
@pytest.mark.parametrize("value", [0, 3, -7, np.int64(3), np.int32(-2), np.uint8(5)])
def test_integer_accepts_python_and_numpy_integers_as_int(value):
    out = integer(value, "n")
    assert out == int(value) and type(out) is int


@pytest.mark.parametrize("value", [True, False, np.bool_(True), 2.0, 2.5, np.float64(2.0), "2", None, [2], Fraction(2)])
def test_integer_refuses_bools_floats_and_non_numbers(value):
    with pytest.raises(ValueError, match=r"n must be an integer, got .* \(\w+\)$"):
        integer(value, "n")


@pytest.mark.parametrize("least, most, good, bad, phrase", [
    (1, None, [1, 10**6], [0, -1], r"an integer >= 1"),
    (0, None, [0, 5], [-1], r"an integer >= 0"),
    (None, 3, [-10, 3], [4], r"an integer <= 3"),
    (1, 6, [1, 6], [0, 7], r"an integer in \[1, 6\]"),
])
def test_integer_bounds_are_inclusive_and_named(least, most, good, bad, phrase):
    for v in good:
        assert integer(v, "n", least, most) == v
    for v in bad:
        with pytest.raises(ValueError, match=rf"^n must be {phrase}, got {v}$"):
            integer(v, "n", least, most)


def test_integer_one_error_states_the_whole_requirement_for_both_failures():
    with pytest.raises(ValueError, match=r"^steps must be an integer >= 1, got 0$"):
        integer(0, "steps", 1)
    with pytest.raises(ValueError, match=r"^steps must be an integer >= 1, got 2\.5 \(float\)$"):
        integer(2.5, "steps", 1)


def test_integer_with_a_type_error_splits_the_message():
    with pytest.raises(TypeError, match=r"^steps must be an integer, got 2\.5 \(float\)$"):
        integer(2.5, "steps", 1, type_error=TypeError)
    with pytest.raises(TypeError, match=r"^steps must be an integer, got True \(bool\)$"):
        integer(True, "steps", 1, type_error=TypeError)
    with pytest.raises(ValueError, match=r"^steps must be >= 1, got 0$"):
        integer(0, "steps", 1, type_error=TypeError)
    with pytest.raises(ValueError, match=r"^hold must be in \[0, 5\], got 6$"):
        integer(6, "hold", 0, 5, type_error=TypeError)


def test_integer_type_error_equal_to_error_is_one_style():
    with pytest.raises(TypeError, match=r"^n must be an integer >= 1, got 0$"):
        integer(0, "n", 1, error=TypeError, type_error=TypeError)


def test_integer_allow_lets_values_through_unchanged():
    assert integer(None, "steps", 1, allow=(None,)) is None
    assert integer(-1, "n_jobs", 1, allow=(-1,)) == -1
    with pytest.raises(ValueError, match=r"^steps must be None or an integer >= 1, got 0$"):
        integer(0, "steps", 1, allow=(None,))
    with pytest.raises(ValueError, match=r"^n_jobs must be an integer >= 1 or -1, got -2$"):
        integer(-2, "n_jobs", 1, allow=(-1,))
    with pytest.raises(ValueError, match=r"^n must be an integer, got None \(NoneType\)$"):
        integer(None, "n")  # None only when allowed


def test_integer_exclude_refuses_values_inside_the_bounds():
    assert integer(-3, "n_jobs", exclude=(0,)) == -3
    with pytest.raises(ValueError, match=r"^n_jobs must be an integer other than 0, got 0$"):
        integer(0, "n_jobs", exclude=(0,))


def test_integer_what_and_note_word_the_message():
    what = "a non-zero integer (-1: all cores)"
    with pytest.raises(ValueError, match=r"^n_jobs must be a non-zero integer \(-1: all cores\), got 0$"):
        integer(0, "n_jobs", exclude=(0,), what=what)
    with pytest.raises(ValueError, match=r"^n_jobs must be a non-zero integer \(-1: all cores\), got 'x' \(str\)$"):
        integer("x", "n_jobs", exclude=(0,), what=what)
    with pytest.raises(TypeError, match=r"^m must be an integer \(None: never\), got 1\.5 \(float\)$"):
        integer(1.5, "m", 1, type_error=TypeError, note="None: never")
    with pytest.raises(ValueError, match=r"^m must be >= 1 \(None: never\), got 0$"):
        integer(0, "m", 1, type_error=TypeError, note="None: never")


def test_positive_int_is_a_type_error_then_a_value_error_with_one_wording():
    assert positive_int(np.int64(4), "obs_dim") == 4
    with pytest.raises(TypeError, match=r"^obs_dim must be an integer >= 1, got 4\.5 \(float\)$"):
        positive_int(4.5, "obs_dim")
    with pytest.raises(ValueError, match=r"^obs_dim must be an integer >= 1, got 0$"):
        positive_int(0, "obs_dim")
    assert positive_int(0, "seed", least=0) == 0


# ------------------------------------------------------------------ positive_real
@pytest.mark.parametrize("value", [1, 0.5, np.float32(0.5), np.float64(2.0), np.int64(3), Fraction(1, 2), 10**30])
def test_positive_real_accepts_real_numbers_as_float(value):
    out = positive_real(value, "x")
    assert out == float(value) and type(out) is float


@pytest.mark.parametrize("value", [True, np.bool_(True), "1.0", None, 1j, np.array([1.0]), [1.0]])
def test_positive_real_refuses_bools_and_non_numbers(value):
    with pytest.raises(ValueError, match=r"^x must be a finite number > 0, got .* \(\w+\)$"):
        positive_real(value, "x")


@pytest.mark.parametrize("value", [0, 0.0, -1.0, math.nan, math.inf, -math.inf, 10**400])
def test_positive_real_refuses_zero_negative_and_non_finite(value):
    with pytest.raises(ValueError, match=r"^x must be a finite number > 0, got "):
        positive_real(value, "x")


def test_positive_real_zero_allows_zero():
    assert positive_real(0, "w", zero=True) == 0.0
    with pytest.raises(ValueError, match=r"^w must be a finite number >= 0, got -0\.1$"):
        positive_real(-0.1, "w", zero=True)


def test_positive_real_most_bounds_an_interval():
    assert positive_real(1, "gamma", most=1) == 1.0
    for bad in (0.0, 1.5, math.nan, "0.9"):
        with pytest.raises(ValueError, match=r"^gamma must be in \(0, 1\], got "):
            positive_real(bad, "gamma", most=1)
    assert positive_real(0, "eps", zero=True, most=1) == 0.0
    with pytest.raises(ValueError, match=r"^eps must be in \[0, 1\], got 2$"):
        positive_real(2, "eps", zero=True, most=1)


def test_positive_real_with_a_type_error_splits_the_message():
    with pytest.raises(TypeError, match=r"^k must be a number, got 'x' \(str\)$"):
        positive_real("x", "k", type_error=TypeError)
    with pytest.raises(ValueError, match=r"^k must be finite and > 0, got -1$"):
        positive_real(-1, "k", type_error=TypeError)
    with pytest.raises(ValueError, match=r"^k must be finite and >= 0 \(N\), got -1$"):
        positive_real(-1, "k", zero=True, type_error=TypeError, note="N")
    with pytest.raises(TypeError, match=r"^dt must be a real number \(s\), got 'a' \(str\)$"):
        positive_real("a", "dt", type_error=TypeError, kind="a real number", note="s")


def test_positive_real_allow_none_and_inf():
    assert positive_real(None, "f", allow=(None,)) is None
    with pytest.raises(TypeError, match=r"^f must be None or a number, got '1' \(str\)$"):
        positive_real("1", "f", allow=(None,), type_error=TypeError)
    with pytest.raises(ValueError, match=r"^f must be None or a finite number > 0 \(N\), got 0$"):
        positive_real(0, "f", allow=(None,), note="N")
    assert positive_real(math.inf, "limit", allow=(math.inf,)) == math.inf
    for bad in (0.0, -math.inf, math.nan):
        with pytest.raises(ValueError, match=r"^limit must be a number > 0 \(inf: no limit\), got "):
            positive_real(bad, "limit", allow=(math.inf,), note="inf: no limit")


def test_positive_real_what_replaces_the_phrase():
    with pytest.raises(ValueError, match=r"^force_limit must be finite and > 0, got 'x' \(str\)$"):
        positive_real("x", "force_limit", what="finite and > 0")


def test_positive_dt():
    assert positive_dt(np.float32(0.02)) == pytest.approx(0.02)
    with pytest.raises(TypeError, match=r"^dt must be a real number \(s\), got '0\.02' \(str\)$"):
        positive_dt("0.02")
    with pytest.raises(ValueError, match=r"^tau must be finite and > 0 \(s\), got 0$"):
        positive_dt(0, "tau")
