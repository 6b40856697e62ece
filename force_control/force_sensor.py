"""The sensors the controller reads: the force sensor and the piston position's noise.

The force sensor sits between flange and cylinder (noise, an optional low-pass filter, its
rate); the piston's position is read every sample, exactly unless a noise is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from force_control.exceptions import ScenarioError
from robot_description.schema import check_fields, param

__all__ = ["ForceSensorParams"]


@dataclass(frozen=True, kw_only=True)
class ForceSensorParams:
    """The force sensor.

    Attributes:
        noise_rms_N: White measurement noise, standard deviation [N].
        cutoff_hz: First-order low-pass in the controller (0: none) [Hz].
        sample_rate_hz: Rate at which the sensor delivers a new reading, held in between; an
            integer fraction of the controller's rate (0: every controller sample) [Hz].
        seed: Seed of the noise generator (a run is reproducible).
        position_noise_rms_m: White noise on the piston position the controller reads, every
            sample (0: exact); the observer is designed for the larger of this and
            `position_loop.position_noise_rms_m` [m].
    """

    noise_rms_N: float = param(0.0, "N", ge=0.0, le=100.0)
    cutoff_hz: float = param(0.0, "Hz", ge=0.0, le=1e6)
    sample_rate_hz: float = param(0.0, "Hz", ge=0.0, le=1e6)
    seed: int = param(0, ge=0, le=2**32 - 1)
    position_noise_rms_m: float = param(0.0, "m", ge=0.0, le=1e-3)

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)

    def compute_hold(self, controller_rate_hz: float) -> int:
        """Controller samples per sensor reading (1: a new reading every sample)."""
        if self.sample_rate_hz <= 0.0:
            return 1
        ratio = controller_rate_hz / self.sample_rate_hz
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ScenarioError(
                f"sensor.sample_rate_hz = {self.sample_rate_hz:g}: must be the controller's rate "
                f"{controller_rate_hz:g} Hz divided by a whole number [Hz]"
            )
        return round(ratio)

    def compute_lag_s(self, controller_rate_hz: float) -> float:
        """The lag the sensor adds to the force the controller sees [s].

        The low-pass filter's time constant plus the mean age of a held reading beyond one
        sample (a first-order model of both).
        """
        lag = 1.0 / (2.0 * math.pi * self.cutoff_hz) if self.cutoff_hz > 0.0 else 0.0
        return lag + 0.5 * (self.compute_hold(controller_rate_hz) - 1) / controller_rate_hz

    def compute_filter_coefficient(self, dt_s: float) -> float:
        """Alpha of f+ = f + alpha (f_measured - f): exact for a first-order lag [-]."""
        if self.cutoff_hz <= 0.0:
            return 1.0
        return -math.expm1(-2.0 * math.pi * self.cutoff_hz * dt_s)
