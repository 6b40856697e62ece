"""The planner's settings: feed, servo rate, approach, ramps, tolerances. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.exceptions import PathError
from robot_description.schema import check_fields, param

__all__ = ["PlannerLimits"]


@dataclass(frozen=True, kw_only=True)
class PlannerLimits:
    """The planner's settings.

    Attributes:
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
        feed_min_m_s: Lowest feed a figuring job's feed profile may command; it sets the
            longest dwell, 1 / (pitch feed_min) [m/s].
        feed_max_m_s: Highest feed a figuring job's feed profile may command; it sets the
            shortest dwell, 1 / (pitch feed_max), an extra uniform removal [m/s].
    """

    feed_m_s: float = param(0.020, "m/s", gt=0.0, le=1.0)
    servo_rate_hz: float = param(1000.0, "Hz", gt=0.0, le=1e5)
    clearance_m: float = param(0.020, "m", gt=0.0, le=1.0)
    home_tip_position_m: tuple[float, float, float] = param((0.0, 0.0, 0.15), "m")
    home_tool_axis: tuple[float, float, float] = param((0.0, 0.0, -1.0), "-", ge=-1.0, le=1.0)
    velocity_scale: float = param(1.0, "-", gt=0.0, le=1.0)
    acceleration_scale: float = param(1.0, "-", gt=0.0, le=1.0)
    transfer_scale: float = param(0.5, "-", gt=0.0, le=1.0)
    leg_jerk_m_s3: float = param(5.0, "m/s^3", gt=0.0, le=1e4)
    wrist_jerk_rad_s3: float = param(30.0, "rad/s^3", gt=0.0, le=1e5)
    descent_speed_m_s: float = param(0.01, "m/s", gt=0.0, le=1.0)
    descent_acceleration_m_s2: float = param(0.1, "m/s^2", gt=0.0, le=100.0)
    descent_jerk_m_s3: float = param(1.0, "m/s^3", gt=0.0, le=1e4)
    ramp_length_m: float = param(0.005, "m", gt=0.0, le=1.0)
    grid_step_m: float = param(0.002, "m", gt=0.0, le=0.1)
    limit_tolerance: float = param(0.01, "-", gt=0.0, le=0.5)
    path_tolerance_m: float = param(10e-6, "m", gt=0.0, le=1e-2)
    axis_tolerance_rad: float = param(math.radians(0.01), "rad", gt=0.0, le=0.1)
    toppra_everywhere: bool = param(False)
    feed_min_m_s: float = param(1e-4, "m/s", gt=0.0, le=1.0)
    feed_max_m_s: float = param(0.05, "m/s", gt=0.0, le=1.0)

    def __post_init__(self) -> None:
        check_fields(self, PathError)
        if self.feed_min_m_s >= self.feed_max_m_s:
            raise PathError(
                f"planner.feed_min_m_s = {self.feed_min_m_s!r}: must be below "
                f"planner.feed_max_m_s = {self.feed_max_m_s!r} [m/s]"
            )
        norm = math.sqrt(sum(x * x for x in self.home_tool_axis))
        if abs(norm - 1.0) > 1e-6:
            raise PathError(
                f"PlannerLimits.home_tool_axis = {self.home_tool_axis}: must be a unit vector"
            )

    @property
    def dt_s(self) -> float:
        """Servo period [s]."""
        return 1.0 / self.servo_rate_hz
