"""Checks shared by the parameter objects: every message names key, value, range and unit."""

from __future__ import annotations

import math

from force_control.exceptions import ScenarioError


def check_number(
    key: str,
    value: object,
    low: float = -math.inf,
    high: float = math.inf,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """`value` as a float if it is a finite number in the range, else `ScenarioError`."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{key} = {value!r}: must be a number [{unit}]")
    number = float(value)
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if not math.isfinite(number) or below or above:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        raise ScenarioError(
            f"{key} = {value!r}: must be in {left}{low:g}, {high:g}{right} [{unit}]"
        )
    return number
