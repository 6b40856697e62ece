"""Number checks whose messages name the key, the value, the allowed range and the unit."""

from __future__ import annotations

import math

from planner.exceptions import PathError


def check_number(
    key: str,
    value: object,
    low: float = -math.inf,
    high: float = math.inf,
    unit: str = "",
    *,
    low_open: bool = False,
    error: type[ValueError] = PathError,
) -> float:
    """`value` as float if it is a finite number in the range, else `error`."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise error(f"{key} = {value!r}: must be a number [{unit}]")
    number = float(value)
    below = number <= low if low_open else number < low
    if not math.isfinite(number) or below or number > high:
        left = "(" if low_open else "["
        raise error(f"{key} = {value!r}: must be in {left}{low:g}, {high:g}] [{unit}]")
    return number
