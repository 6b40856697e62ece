"""`Trajectory`: the delivered motion, one row per servo sample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["SEGMENTS", "Trajectory"]

SEGMENTS = ("approach", "polish", "retract")
"""Names of the segment codes 0, 1, 2."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class Trajectory:
    """Servo-rate samples of the whole job (arrays of N rows).

    Attributes:
        t_s: Time [s], uniform at the servo rate.
        segment: Segment code per sample (index into `SEGMENTS`).
        s_m: Arc length along the polishing path (0 before, its length after) [m].
        tip_position_m: Tool tip in the world frame, N x 3 [m].
        tool_axis: Unit tool axis, N x 3.
        feed_m_s: Tool tip speed [m/s].
        q: Serial-equivalent joints, N x 5 [rad, rad, m, rad, rad].
        actuators: Leg lengths and wrist angles, N x 5 [m, m, m, rad, rad].
        actuator_velocity: N x 5 [m/s, rad/s].
        actuator_acceleration: N x 5 [m/s^2, rad/s^2].
        path_speed_m_s: ds/dt on the polishing segment, 0 elsewhere [m/s].
    """

    t_s: FloatArray
    segment: NDArray[np.int8]
    s_m: FloatArray
    tip_position_m: FloatArray
    tool_axis: FloatArray
    feed_m_s: FloatArray
    q: FloatArray
    actuators: FloatArray
    actuator_velocity: FloatArray
    actuator_acceleration: FloatArray
    path_speed_m_s: FloatArray

    @property
    def duration_s(self) -> float:
        """Last sample's time [s]."""
        return float(self.t_s[-1])

    def mask(self, name: str) -> NDArray[np.bool_]:
        """Samples of one segment ("approach", "polish", "retract")."""
        return self.segment == SEGMENTS.index(name)
