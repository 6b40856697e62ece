"""trajectory.csv: the delivered motion, one row per servo sample (design.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner import SEGMENTS, Trajectory
from process.tables import read_csv_columns, write_csv_columns

__all__ = ["TRAJECTORY_COLUMNS", "read_trajectory_csv", "write_trajectory_csv"]

TRAJECTORY_COLUMNS = (
    "t_s",
    "segment",
    "s_m",
    "x_m",
    "y_m",
    "z_m",
    "ax",
    "ay",
    "az",
    "feed_m_s",
    "central_u1_rad",
    "central_u2_rad",
    "central_p_m",
    "wrist_1_rad",
    "wrist_2_rad",
    "leg1_m",
    "leg2_m",
    "leg3_m",
    "u_m",
    "v_m",
)


def write_trajectory_csv(
    path: str | Path, trajectory: Trajectory, surface_uv_m: np.ndarray
) -> None:
    """Write the trajectory (positions to 0.1 µm, angles to 1 µrad).

    Args:
        path: The file.
        trajectory: The delivered trajectory.
        surface_uv_m: The tool tip in the workpiece's surface coordinates (u, v) at every
            sample, n x 2 [m].
    """
    tr = trajectory
    names = np.array(SEGMENTS)[tr.segment]
    columns = [
        tr.t_s,
        names,
        tr.s_m,
        *tr.tip_position_m.T,
        *tr.tool_axis.T,
        tr.feed_m_s,
        *tr.q.T,
        *tr.actuators[:, :3].T,
        *np.asarray(surface_uv_m).T,
    ]
    formats = ["%.4f", "s", "%.7f"] + ["%.7f"] * 3 + ["%.8f"] * 3 + ["%.6f"]
    formats += ["%.8f", "%.8f", "%.7f", "%.8f", "%.8f", "%.7f", "%.7f", "%.7f"]
    formats += ["%.7f", "%.7f"]
    write_csv_columns(path, TRAJECTORY_COLUMNS, columns, formats)


def read_trajectory_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read trajectory.csv back into columns."""
    return read_csv_columns(path)
