"""Argument checks shared by the envs and the SB3 plugins: each returns the value as a plain
Python number or raises a ``ValueError`` that names the argument and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_int(name: str, value: Any, minimum: int = 1, maximum: int | None = None) -> int:
    """``value`` as an int of at least ``minimum`` and at most ``maximum`` (bools are not ints
    here, nor are floats such as ``2.0``)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise ValueError(f"{name} must be an integer {allowed}, got {value!r}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be an integer in [{minimum}, {maximum}], got {value!r}")
    return int(value)


def check_number(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    strict: bool = False,
) -> float:
    """``value`` as a finite float, at least ``low`` (above it if ``strict``), at most ``high``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (value <= low if strict else value < low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return value


def check_range(
    name: str, value: Any, *, low: float | None = None, high: float | None = None
) -> tuple[float, float]:
    """``value`` as a finite ``(low, high)`` pair of floats with ``low <= high``, both within
    ``[low, high]`` of the allowed bounds where given."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a (low, high) pair of numbers, got {value!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise ValueError(
            f"{name} must be a finite (low, high) pair with low <= high, got {value!r}"
        )
    if (low is not None and lo < low) or (high is not None and hi > high):
        allowed = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
        raise ValueError(f"{name} must lie within {allowed}, got {value!r}")
    return lo, hi


def check_fraction(name: str, value: Any) -> float:
    """``value`` as a float in ``[0, 1)`` (a share, a decay rate, an Adam beta)."""
    value = check_number(name, value, low=0.0)
    if value >= 1.0:
        raise ValueError(f"{name} must be in [0, 1), got {value!r}")
    return value


def check_ints(name: str, values: Any, minimum: int = 1) -> tuple[int, ...]:
    """``values`` as a tuple of ints of at least ``minimum`` each (e.g. hidden layer widths;
    it may be empty)."""
    if isinstance(values, str | bytes) or not hasattr(values, "__iter__"):
        raise ValueError(f"{name} must be a sequence of integers >= {minimum}, got {values!r}")
    return tuple(check_int(f"{name}[{i}]", v, minimum) for i, v in enumerate(values))
