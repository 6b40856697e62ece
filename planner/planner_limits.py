"""The planner's settings: feed, servo rate, approach, ramps, tolerances. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner._validation import check_number
from planner.exceptions import PathError

__all__ = ["PlannerLimits"]


@dataclass(frozen=True, kw_only=True)
class PlannerLimits:
    """Attributes:
    feed_m_s: Commanded tool feed on the polishing segment (the paper's robot: 20 mm/s) [m/s].
    servo_rate_hz: Rate of the delivered samples [Hz].
    clearance_m: Height above the path's start and end, along the normal, where the
        approach and retract moves begin and end [m].
    home_tip_position_m: Tool tip at the home pose [m].
    home_tool_axis: Tool axis at the home pose (unit).
    velocity_scale: Fraction of each actuator's speed limit the planner may use [-].
    acceleration_scale: Fraction of each actuator's acceleration limit [-].
    transfer_scale: Fraction of the limits used by the home <-> clearance moves [-].
    leg_jerk_m_s3: Jerk limit of the legs in the ruckig moves [m/s^3].
    wrist_jerk_rad_s3: Jerk limit of the wrist in the ruckig moves [rad/s^3].
    descent_speed_m_s: Speed of the descent onto (and lift-off from) the surface [m/s].
    descent_acceleration_m_s2: Its acceleration limit [m/s^2].
    descent_jerk_m_s3: Its jerk limit [m/s^3].
    ramp_length_m: Path length over which the feed rises from rest and falls back [m].
    grid_step_m: toppra's grid spacing (ten times finer on the ramps) [m].
    limit_tolerance: Relative excess over a velocity/acceleration limit accepted at a sample.
    path_tolerance_m: Largest tip distance from the planned surface path [m].
    axis_tolerance_rad: Largest tool-axis angle from the surface normal [rad].
    toppra_everywhere: Time the whole path by toppra, not only where a limit binds
        (`feed_time_law.py`: the same law, ~0.05 s per metre slower; for cross-checks).
    """

    feed_m_s: float = 0.020
    servo_rate_hz: float = 1000.0
    clearance_m: float = 0.020
    home_tip_position_m: tuple[float, float, float] = (0.0, 0.0, 0.15)
    home_tool_axis: tuple[float, float, float] = (0.0, 0.0, -1.0)
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    transfer_scale: float = 0.5
    leg_jerk_m_s3: float = 5.0
    wrist_jerk_rad_s3: float = 30.0
    descent_speed_m_s: float = 0.01
    descent_acceleration_m_s2: float = 0.1
    descent_jerk_m_s3: float = 1.0
    ramp_length_m: float = 0.005
    grid_step_m: float = 0.002
    limit_tolerance: float = 0.01
    path_tolerance_m: float = 10e-6
    axis_tolerance_rad: float = math.radians(0.01)
    toppra_everywhere: bool = False

    def __post_init__(self) -> None:
        positive = {
            "feed_m_s": (1.0, "m/s"),
            "servo_rate_hz": (1e5, "Hz"),
            "clearance_m": (1.0, "m"),
            "velocity_scale": (1.0, "-"),
            "acceleration_scale": (1.0, "-"),
            "transfer_scale": (1.0, "-"),
            "leg_jerk_m_s3": (1e4, "m/s^3"),
            "wrist_jerk_rad_s3": (1e5, "rad/s^3"),
            "descent_speed_m_s": (1.0, "m/s"),
            "descent_acceleration_m_s2": (100.0, "m/s^2"),
            "descent_jerk_m_s3": (1e4, "m/s^3"),
            "ramp_length_m": (1.0, "m"),
            "grid_step_m": (0.1, "m"),
            "limit_tolerance": (0.5, "-"),
            "path_tolerance_m": (1e-2, "m"),
            "axis_tolerance_rad": (0.1, "rad"),
        }
        for key, (high, unit) in positive.items():
            check_number(f"planner.{key}", getattr(self, key), 0.0, high, unit, low_open=True)
        if not isinstance(self.toppra_everywhere, bool):
            raise PathError(
                f"planner.toppra_everywhere = {self.toppra_everywhere!r}: must be true or false"
            )
        for key in ("home_tip_position_m", "home_tool_axis"):
            value = getattr(self, key)
            if len(value) != 3 or not all(
                isinstance(x, int | float) and math.isfinite(x) for x in value
            ):
                raise PathError(f"planner.{key} = {value!r}: must be 3 finite numbers")
        norm = math.sqrt(sum(x * x for x in self.home_tool_axis))
        if abs(norm - 1.0) > 1e-6:
            raise PathError(
                f"planner.home_tool_axis = {self.home_tool_axis}: must be a unit vector"
            )

    @property
    def dt_s(self) -> float:
        """Servo period [s]."""
        return 1.0 / self.servo_rate_hz
