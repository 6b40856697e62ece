"""trajectory.csv: the delivered motion, one row per servo sample (design.md).

Beyond `[output] csv_max_rows` rows it is trajectory.parquet, the same columns
(`process.tables.write_table`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner import SEGMENTS, Trajectory
from process.tables import CSV_MAX_ROWS, LabelColumn, read_table, write_table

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
    path: str | Path,
    trajectory: Trajectory,
    surface_uv_m: np.ndarray,
    *,
    csv_max_rows: int = CSV_MAX_ROWS,
) -> Path:
    """Write the trajectory (CSV: positions to 0.1 µm, angles to 1 µrad); returns its path.

    Longer than `csv_max_rows`: `path` with the suffix .parquet (full float64 values).

    Args:
        path: The file.
        trajectory: The delivered trajectory.
        surface_uv_m: The tool tip in the workpiece's surface coordinates (u, v) at every
            sample, n x 2 [m].
        csv_max_rows: Most rows written as CSV.
    """
    tr = trajectory
    names = LabelColumn(tr.segment, tuple(SEGMENTS))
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
    return write_table(path, TRAJECTORY_COLUMNS, columns, formats, csv_max_rows=csv_max_rows)


def read_trajectory_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read trajectory.csv (or trajectory.parquet) back into columns."""
    return read_table(path)
