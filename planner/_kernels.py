"""numba kernels of the planner: one pass over the servo samples, no N x 5 temporaries.

At 1 kHz and 20 mm/s a metre of path is 50 000 samples; what numpy would do here in a few
whole-array steps costs more in fresh temporaries than in arithmetic. All kernels live in this
file (numba's on-disk cache only notices changes to a kernel's own file).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def compute_rates(nodes, d1_table, d2_table, s, sd, sdd):
    """Actuator velocities and accelerations (N x 5) along a time law s(t).

    Between `nodes` (increasing, >= 2) da/ds is the cubic Hermite of the tables (M x 5) of
    da/ds and d2a/ds2, d2a/ds2 is linear; velocity = a' sd, acceleration = a'' sd^2 + a' sdd.
    Any order of s works; non-decreasing s (a time line) is one pass over the nodes.
    """
    n, m = s.size, nodes.size
    dof = d1_table.shape[1]
    velocity = np.empty((n, dof))
    acceleration = np.empty((n, dof))
    j = 0
    for i in range(n):
        while j < m - 2 and s[i] >= nodes[j + 1]:
            j += 1
        while j > 0 and s[i] < nodes[j]:
            j -= 1
        step = nodes[j + 1] - nodes[j]
        w = (s[i] - nodes[j]) / step
        # a' by cubic Hermite (its slopes a'' are in the table), a'' linear.
        h00 = (1.0 + 2.0 * w) * (1.0 - w) ** 2
        h10 = w * (1.0 - w) ** 2 * step
        h01 = w * w * (3.0 - 2.0 * w)
        h11 = w * w * (w - 1.0) * step
        for k in range(dof):
            d1 = (
                h00 * d1_table[j, k]
                + h10 * d2_table[j, k]
                + h01 * d1_table[j + 1, k]
                + h11 * d2_table[j + 1, k]
            )
            d2 = d2_table[j, k] + w * (d2_table[j + 1, k] - d2_table[j, k])
            velocity[i, k] = d1 * sd[i]
            acceleration[i, k] = d2 * sd[i] * sd[i] + d1 * sdd[i]
    return velocity, acceleration


@njit(cache=True, nogil=True)
def compute_column_peaks(values):
    """Largest |value| per column (k) and the row where it occurs (k)."""
    n, k = values.shape
    peak = np.zeros(k)
    row = np.zeros(k, dtype=np.int64)
    for i in range(n):
        for j in range(k):
            v = abs(values[i, j])
            # Larger, or NaN; a NaN peak stays (it must not pass a check).
            if peak[j] == peak[j] and not (v <= peak[j]):
                peak[j] = v
                row[j] = i
    return peak, row


@njit(cache=True, nogil=True)
def compute_pose_errors(tip, axis, planned_tip, planned_axis):
    """Largest tip distance [m] and axis angle [rad] between two pose lists, with their rows."""
    worst_tip, worst_key = 0.0, 0.0
    tip_row, axis_row = 0, 0
    for i in range(tip.shape[0]):
        dx = tip[i, 0] - planned_tip[i, 0]
        dy = tip[i, 1] - planned_tip[i, 1]
        dz = tip[i, 2] - planned_tip[i, 2]
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        # The angle grows with key = |a x b| for a . b > 0 and with 2 - |a x b| beyond 90 deg:
        # the arctangent is only taken at the worst row.
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        bx, by, bz = planned_axis[i, 0], planned_axis[i, 1], planned_axis[i, 2]
        cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        sine = math.sqrt(cx * cx + cy * cy + cz * cz)
        key = sine if ax * bx + ay * by + az * bz > 0.0 else 2.0 - sine
        # Larger, or NaN; a NaN stays the worst (it must not pass a check).
        if worst_tip == worst_tip and not (distance <= worst_tip):
            worst_tip, tip_row = distance, i
        if worst_key == worst_key and not (key <= worst_key):
            worst_key, axis_row = key, i
    worst_axis = 0.0
    if tip.shape[0] > 0:
        k = axis_row
        ax, ay, az = axis[k, 0], axis[k, 1], axis[k, 2]
        bx, by, bz = planned_axis[k, 0], planned_axis[k, 1], planned_axis[k, 2]
        cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        # The angle from the cross and dot products: accurate for tiny angles too.
        worst_axis = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)
        if worst_key != worst_key:
            worst_axis = np.nan
    return worst_tip, tip_row, worst_axis, axis_row


@njit(cache=True, nogil=True)
def sample_time_law(t_grid, s_grid, sd_grid, t):
    """s, ds/dt, d2s/dt2 at times t of a law with constant path acceleration between grid points.

    t is clipped to [t_grid[0], t_grid[-1]]; non-decreasing t is one pass over the grid.
    """
    n, m = t.size, t_grid.size
    s = np.empty(n)
    sd = np.empty(n)
    sdd = np.empty(n)
    j = 0
    for i in range(n):
        ti = min(max(t[i], t_grid[0]), t_grid[m - 1])
        while j < m - 2 and ti >= t_grid[j + 1]:
            j += 1
        while j > 0 and ti < t_grid[j]:
            j -= 1
        accel = (sd_grid[j + 1] ** 2 - sd_grid[j] ** 2) / (2.0 * (s_grid[j + 1] - s_grid[j]))
        tau = ti - t_grid[j]
        sd[i] = max(sd_grid[j] + accel * tau, 0.0)
        s[i] = min(s_grid[j] + sd_grid[j] * tau + 0.5 * accel * tau * tau, s_grid[m - 1])
        sdd[i] = accel
    return s, sd, sdd
