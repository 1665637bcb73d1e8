"""The shared argument checks accept plain and numpy numbers and name the argument otherwise."""

import math

import numpy as np
import pytest

from coachgan_envs.checks import check_fraction, check_int, check_ints, check_number, check_range


def test_check_int_returns_python_ints():
    assert check_int("n", np.int64(3)) == 3 and type(check_int("n", np.int64(3))) is int
    assert check_int("n", 0, minimum=0) == 0


@pytest.mark.parametrize("value", [0, -2, True, 2.0, "3", None])
def test_check_int_rejects(value):
    with pytest.raises(ValueError, match=r"n_links must be an integer >= 1"):
        check_int("n_links", value)


def test_check_number_bounds():
    assert check_number("x", np.float32(0.5)) == 0.5
    assert type(check_number("x", 2)) is float
    assert check_number("x", 0, low=0.0) == 0.0
    with pytest.raises(ValueError, match=r"x must be > 0"):
        check_number("x", 0, low=0.0, strict=True)
    with pytest.raises(ValueError, match=r"x must be >= 1"):
        check_number("x", 0.5, low=1)


@pytest.mark.parametrize(
    ("value", "message"),
    [(math.inf, "finite"), (math.nan, "finite"), (False, "a number"), ("1", "a number")],
)
def test_check_number_rejects(value, message):
    with pytest.raises(ValueError, match=f"alpha must be {message}"):
        check_number("alpha", value)


def test_upper_bounds():
    assert check_int("n", 5, minimum=1, maximum=5) == 5
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, 5\], got 6"):
        check_int("n", 6, maximum=5)
    assert check_number("x", 1.0, high=1.0) == 1.0
    with pytest.raises(ValueError, match=r"x must be <= 1.0"):
        check_number("x", 1.5, high=1.0)


def test_check_range():
    assert check_range("r", np.array([1, 2])) == (1.0, 2.0)
    assert check_range("r", (0.0, 0.0), low=0.0) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        ((2.0, 1.0), {}, "low <= high"),
        ((0.0, math.inf), {}, "finite"),
        ((1.0,), {}, r"a \(low, high\) pair"),
        (5.0, {}, r"a \(low, high\) pair"),
        ((-1.0, 1.0), {"low": 0.0}, r"within \[0.0, inf\]"),
        ((0.0, 3.0), {"high": 2.0}, r"within \[-inf, 2.0\]"),
    ],
)
def test_check_range_rejects(value, kwargs, message):
    with pytest.raises(ValueError, match=f"speeds must .*{message}"):
        check_range("speeds", value, **kwargs)


def test_check_fraction_and_check_ints():
    assert check_fraction("beta", 0.0) == 0.0
    for bad in (1.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="beta must"):
            check_fraction("beta", bad)
    assert check_ints("net_arch", [64, np.int64(32)]) == (64, 32) and check_ints("h", ()) == ()
    with pytest.raises(ValueError, match=r"net_arch\[1\] must be an integer >= 1, got 0"):
        check_ints("net_arch", [64, 0])
    with pytest.raises(ValueError, match="net_arch must be a sequence"):
        check_ints("net_arch", "64")
