"""force.csv: the force loop trace, one row per controller sample (design.md).

Beyond `[output] csv_max_rows` rows it is force.parquet, the same columns
(`process.tables.write_table`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from force_control import ForceTrace
from process.tables import read_table, write_table

__all__ = ["FORCE_COLUMNS", "read_force_csv", "write_force_csv"]

FORCE_COLUMNS = (
    "t_s",
    "s_m",
    "f_desired_N",
    "f_contact_N",
    "y_piston_m",
    "u_valve_V",
    "k_e_true_N_per_m",
    "k_e_hat_N_per_m",
    "y_e_true_m",
    "y_e_hat_m",
)
_FORMATS = ("%.4f", "%.6f", "%.4f", "%.5f", "%.8f", "%.5f", "%.2f", "%.2f", "%.8f", "%.8f")


def write_force_csv(
    path: str | Path,
    trace: ForceTrace,
    arc_length_m: ArrayLike | None = None,
    *,
    csv_max_rows: int | None = None,
) -> Path:
    """Write the trace; `s_m` is the path's arc length, empty without a path.

    Longer than `csv_max_rows` (default: never, `polishplan force` writes force.csv):
    `path` with the suffix .parquet. Returns the path written.
    """
    n = trace.t_s.size
    s = np.full(n, np.nan) if arc_length_m is None else np.asarray(arc_length_m, dtype=float)
    columns = [
        trace.t_s,
        s,
        trace.f_desired_N,
        trace.f_contact_N,
        trace.y_piston_m,
        trace.u_valve_V,
        trace.k_e_true_N_per_m,
        trace.k_e_hat_N_per_m,
        trace.y_e_true_m,
        trace.y_e_hat_m,
    ]
    limit = n if csv_max_rows is None else csv_max_rows
    return write_table(path, FORCE_COLUMNS, columns, _FORMATS, csv_max_rows=limit)


def read_force_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read force.csv (or force.parquet) back into columns (empty cells are NaN)."""
    return read_table(path)
