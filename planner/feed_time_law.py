"""The polishing time law: the commanded feed where the limits allow it, toppra elsewhere.

Polishing asks for a constant feed, so the time law's speed cap is the feed (with smooth ramps
from and to rest at the ends). Where the feed, held constant, keeps every actuator's speed and
acceleration under `FREE_MARGIN` of its limit, the fastest law is the cap itself: toppra's
answer there is the cap, at a cost of ~0.05 s per metre of path. So toppra solves only the
windows that need it: the two ramps and every stretch where some limit binds, each widened
until toppra can join it to the constant feed at both ends (a window that cannot decelerate
in time is widened again, up to the whole path). The result is the time-optimal law under the
cap: the pieces toppra solves are optimal with the feed at their ends, and nothing can be
faster than the cap elsewhere.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.exceptions import TimeParameterizationError
from planner.time_parameterization import TimeLaw, compute_time_law, time_law_from_speeds

__all__ = ["FREE_MARGIN", "compute_feed_time_law"]

FloatArray = NDArray[np.float64]
FREE_MARGIN = 0.9
"""Largest fraction of a limit the constant feed may use on a stretch toppra does not solve."""
WIDENING_M = 0.01
"""First widening of a toppra window on each side [m] (doubled on each retry)."""


def _windows(bound: NDArray[np.bool_], grid: FloatArray, widen_m: float) -> list[list[int]]:
    """Grid index ranges [first, last] covering the bound points, widened and merged."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bound.astype(np.int8), [0]])))
    windows: list[list[int]] = []
    for begin, end in zip(edges[::2], edges[1::2] - 1, strict=True):
        first = int(np.searchsorted(grid, grid[begin] - widen_m, side="left"))
        last = int(np.searchsorted(grid, grid[end] + widen_m, side="right")) - 1
        if windows and first <= windows[-1][1]:
            windows[-1][1] = max(windows[-1][1], last)
        else:
            windows.append([first, last])
    return windows


def compute_feed_time_law(
    path: Callable[[FloatArray, int], FloatArray],
    gridpoints: FloatArray,
    velocity_limit: FloatArray,
    acceleration_limit: FloatArray,
    feed_m_s: float,
    feed_cap: Callable[[FloatArray], FloatArray],
) -> tuple[TimeLaw, list[tuple[float, float]]]:
    """The fastest rest-to-rest law under `feed_cap` (<= feed_m_s) within the limits.

    Args:
        path: As `compute_time_law`'s: a, da/ds, d2a/ds2 at s (order 0, 1, 2).
        gridpoints: The grid from 0 to the path length [m].
        velocity_limit, acceleration_limit: Per actuator [m/s, rad/s; m/s^2, rad/s^2].
        feed_m_s: The commanded feed, the cap's value away from the ramps [m/s].
        feed_cap: Largest ds/dt at each s [m/s].

    Returns:
        The time law and the stretches [s_start, s_end] [m] that toppra solved.

    Raises:
        TimeParameterizationError: toppra found no feasible law even on the whole path.
    """
    grid = np.asarray(gridpoints, dtype=float)
    cap = np.asarray(feed_cap(grid), dtype=float)
    d1, d2 = path(grid, 1), path(grid, 2)
    use = np.maximum(
        np.max(np.abs(d1) / velocity_limit, axis=1) * feed_m_s,
        np.max(np.abs(d2) / acceleration_limit, axis=1) * feed_m_s**2,
    )
    bound = (use > FREE_MARGIN) | (cap < feed_m_s)
    n = grid.size

    def solve(first: int, last: int) -> TimeLaw:
        return compute_time_law(
            path,
            grid[first : last + 1],
            velocity_limit,
            acceleration_limit,
            feed_cap,
            sd_start=0.0 if first == 0 else feed_m_s,
            sd_end=0.0 if last == n - 1 else feed_m_s,
        )

    widen = WIDENING_M
    while True:
        windows = _windows(bound, grid, widen)
        try:
            laws = [solve(first, last) for first, last in windows]
            break
        except TimeParameterizationError:
            if windows == [[0, n - 1]]:
                raise
            # Some window is too short to slow down from the feed in time: widen them all.
            widen *= 2.0
    s = np.concatenate([law.s_grid for law in laws])
    sd = np.concatenate([law.sd_grid for law in laws])
    stretches = [(float(law.s_grid[0]), float(law.s_grid[-1])) for law in laws]
    return time_law_from_speeds(s, sd), stretches
