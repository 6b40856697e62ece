"""The force sensor between flange and cylinder: noise and an optional low-pass filter."""

from __future__ import annotations

import math
from dataclasses import dataclass

from force_control._validation import check_number

__all__ = ["ForceSensorParams"]


@dataclass(frozen=True, kw_only=True)
class ForceSensorParams:
    """Attributes:
    noise_rms_N: White measurement noise, standard deviation [N].
    cutoff_hz: First-order low-pass in the controller (0: none) [Hz].
    seed: Seed of the noise generator (a run is reproducible).
    """

    noise_rms_N: float = 0.0
    cutoff_hz: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_number("sensor.noise_rms_N", self.noise_rms_N, 0.0, 100.0, "N")
        check_number("sensor.cutoff_hz", self.cutoff_hz, 0.0, 1e6, "Hz")
        check_number("sensor.seed", self.seed, 0, 2**32 - 1, "-")

    def compute_filter_coefficient(self, dt_s: float) -> float:
        """alpha of f+ = f + alpha (f_measured - f): exact for a first-order lag [-]."""
        if self.cutoff_hz <= 0.0:
            return 1.0
        return -math.expm1(-2.0 * math.pi * self.cutoff_hz * dt_s)
