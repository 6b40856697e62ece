"""Signals given as breakpoints: force setpoints F_d(t), environment k_e(t) and y_e(t)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from force_control.exceptions import ScenarioError

__all__ = ["INTERPOLATIONS", "Profile"]

INTERPOLATIONS = ("previous", "linear")


@dataclass(frozen=True, kw_only=True, eq=False)
class Profile:
    """A scalar signal of time.

    Attributes:
        times_s: Breakpoints, non-decreasing, the first at 0 [s]. A repeated time is a jump.
        values: Value from each breakpoint on [unit of the signal].
        interpolation: "previous" holds each value until the next breakpoint (steps);
            "linear" interpolates between breakpoints.
        name: Key path used in error messages.
    """

    times_s: NDArray[np.float64]
    values: NDArray[np.float64]
    interpolation: str = "previous"
    name: str = "profile"

    def __post_init__(self) -> None:
        times = np.atleast_1d(np.asarray(self.times_s, dtype=float))
        values = np.atleast_1d(np.asarray(self.values, dtype=float))
        if times.ndim != 1 or times.shape != values.shape or times.size == 0:
            raise ScenarioError(
                f"{self.name}: times_s and values must be lists of the same length >= 1, got "
                f"{times.size} and {values.size}"
            )
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
            raise ScenarioError(f"{self.name}: times_s and values must be finite")
        if times[0] != 0.0:
            raise ScenarioError(f"{self.name}.times_s[0] = {times[0]}: must be 0 [s]")
        if np.any(np.diff(times) < 0.0):
            i = int(np.argmax(np.diff(times) < 0.0)) + 1
            raise ScenarioError(
                f"{self.name}.times_s[{i}] = {times[i]}: must be >= times_s[{i - 1}] = "
                f"{times[i - 1]} [s]"
            )
        if self.interpolation not in INTERPOLATIONS:
            raise ScenarioError(
                f"{self.name}.interpolation = {self.interpolation!r}: must be one of "
                f"{list(INTERPOLATIONS)}"
            )
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value: float, name: str = "profile") -> Profile:
        """A signal that keeps one value."""
        return cls(times_s=np.array([0.0]), values=np.array([float(value)]), name=name)

    def sample(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """The signal at times t [s]."""
        t = np.asarray(t_s, dtype=float)
        if self.interpolation == "linear":
            return np.interp(t, self.times_s, self.values)
        index = np.searchsorted(self.times_s, t, side="right") - 1
        return self.values[np.clip(index, 0, self.values.size - 1)]
