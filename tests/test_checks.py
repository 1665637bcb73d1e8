"""The shared argument checks accept plain and numpy numbers and name the argument otherwise."""

import math

import numpy as np
import pytest

from coachgan_envs.checks import check_int, check_number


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
