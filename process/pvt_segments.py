"""Where the PVT segments of a motion program begin and end (every dialect, one code path).

The controller runs each segment as the cubic through (p0, v0) -> (p1, v1) in its time. The
rule ("longest"): from each boundary, the segment ends at the latest servo sample j, no further
than the dialect's longest segment and the next mandatory boundary (rest points, force setpoint
changes, the last sample), for which the cubic through the *printed* end points keeps, at every
servo sample in between, the tool tip within the tolerance of the plan and every actuator
within its position range, speed and acceleration limits. The older rule ("fixed") puts a
boundary every `segment_time_ms` and halves what does not fit.

The search measures the tip deviation to first order, dtip = J(a) (cubic - a), with J the
tip's Jacobian with respect to the actuators at each planned sample (the linearisation error is
second order: ~3e-9 m at a 0.04 mm actuator deviation, test_pvt_segments); the chosen segments
are then re-checked by the exact forward kinematics and any that miss are halved
(`refine_boundaries`).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from planner import Trajectory
from robot_description import HybridRobot

__all__ = [
    "LINEARIZATION_MARGIN",
    "PLAN_TABLE_RESOLUTION_M",
    "SegmentPlan",
    "compute_hermite",
    "compute_segment_deviations",
    "compute_tip_jacobians",
    "find_mandatory_boundaries",
    "find_rest",
    "printed_actuators",
    "refine_boundaries",
    "sample_cubics",
    "select_boundaries",
]

FloatArray = NDArray[np.float64]
DECIMALS = (4, 4, 4, 5, 5)
"""Printed decimals of U V W [mm] and A B [deg], positions and velocities alike."""
PRINT_SCALE = np.array([1e3, 1e3, 1e3, 180.0 / np.pi, 180.0 / np.pi]) * 10.0 ** np.array(DECIMALS)
"""SI actuator value x this, rounded to an integer: the printed digits (`printed_actuators`)."""
LINEARIZATION_MARGIN = 1e-3
"""The search accepts a first-order deviation up to tolerance x (1 - this), so that the exact
re-check (whose value differs by ~1e-4 relative at 0.02 mm, ~2e-3 at 1 mm) seldom has to split
a segment."""
PLAN_TABLE_RESOLUTION_M = 1e-7
"""trajectory.csv prints the tip to 0.1 um (0.05 um rounding a coordinate, 0.087 um in norm):
the exporter keeps this much below the tolerance, so that `check-program`, which compares with
the table, finds the same program within the tolerance."""
CHUNK_SAMPLES = 1 << 19
PROBES = (4, 2, 6, 1, 3, 5, 7)  # eighths of a segment, checked first
JACOBIAN_STRIDE = 10  # samples between exact Jacobians in the search
FD_STEP = 1e-7  # [m] or [rad]: forward differences of the exact forward kinematics


@dataclass(frozen=True)
class SegmentPlan:
    """Segment boundaries (sample indices, first 0, last N - 1) and what the exact check saw.

    Attributes:
        bounds: Sample index of every boundary, increasing.
        max_tip_deviation_m: Largest tip distance from the plan at any servo sample [m].
        refined: Segments the exact check had to split.
        rest: Samples at rest (every actuator below 1e-6 of its speed limit; both ends).
    """

    bounds: NDArray[np.intp]
    max_tip_deviation_m: float
    refined: int
    rest: NDArray[np.bool_]


def compute_hermite(
    p0: FloatArray,
    v0: FloatArray,
    p1: FloatArray,
    v1: FloatArray,
    duration: float | FloatArray,
    tau: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The PVT cubic through (p0, v0) -> (p1, v1) over `duration`, at local times tau.

    Everything broadcasts against tau[:, None] (one row per time, one column per axis):
    positions, velocities and accelerations come back as len(tau) x axes.
    """
    h = np.asarray(duration, dtype=float)
    if h.ndim == 1:
        h = h[:, None]
    t = np.asarray(tau, dtype=float)[:, None]
    dp = p1 - p0
    c2 = (3 * dp - (2 * v0 + v1) * h) / h**2
    c3 = (-2 * dp + (v0 + v1) * h) / h**3
    position = p0 + v0 * t + c2 * t**2 + c3 * t**3
    velocity = v0 + 2 * c2 * t + 3 * c3 * t**2
    acceleration = 2 * c2 + 6 * c3 * t
    return position, velocity, acceleration


def printed_actuators(values: FloatArray) -> FloatArray:
    """Actuator values (m, rad; or m/s, rad/s) as the program prints them, back in SI."""
    return _round_scaled(np.ascontiguousarray(values, dtype=float), PRINT_SCALE)


@njit(cache=True, nogil=True)
def _round_scaled(values, up):
    """round-half-even(values x up) / up, per column."""
    out = np.empty_like(values)
    for k in range(values.shape[0]):
        for m in range(values.shape[1]):
            out[k, m] = np.rint(values[k, m] * up[m]) / up[m]
    return out


def find_rest(robot: HybridRobot, trajectory: Trajectory) -> NDArray[np.bool_]:
    """Samples at rest: every actuator below 1e-6 of its speed limit; both ends always."""
    bound = 1e-6 * robot.geometry.actuator_velocity_limit
    rest = _below(np.ascontiguousarray(trajectory.actuator_velocity), bound)
    rest[0] = rest[-1] = True
    return rest


@njit(cache=True, nogil=True)
def _below(values, bound):
    """Rows whose every |value| lies below its column's bound."""
    out = np.ones(values.shape[0], dtype=np.bool_)
    for k in range(values.shape[0]):
        for m in range(values.shape[1]):
            if abs(values[k, m]) >= bound[m]:
                out[k] = False
                break
    return out


def find_mandatory_boundaries(
    robot: HybridRobot,
    trajectory: Trajectory,
    force_setpoint_N: FloatArray,
    rest: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """Samples that must be boundaries: both ends, the edges of every rest, force changes."""
    rest = find_rest(robot, trajectory) if rest is None else rest
    mandatory = np.zeros(rest.size, dtype=bool)
    mandatory[[0, -1]] = True
    # The first and last sample of each run at rest: the cubic between them stands still.
    mandatory[1:] |= rest[1:] & ~rest[:-1]
    mandatory[:-1] |= rest[:-1] & ~rest[1:]
    force = np.asarray(force_setpoint_N, dtype=float)
    mandatory[np.flatnonzero(np.diff(force) != 0.0) + 1] = True
    return mandatory


def compute_tip_jacobians(
    robot: HybridRobot, actuators: FloatArray, q: FloatArray, stride: int = 1
) -> FloatArray:
    """D tip / d actuators (N x 3 x 5) [m/m, m/rad] by forward differences of the exact FK.

    With `stride` > 1, the differences are taken at every stride-th sample (and the last) and
    interpolated linearly in between (as the search does): the Jacobian changes little in a
    few milliseconds (test_pvt_segments bounds the difference), and the search costs less.
    """
    at, coarse = _coarse_jacobians(robot, actuators, q, stride)
    return coarse if at.size == actuators.shape[0] else _interpolate(coarse, at, actuators.shape[0])


def _coarse_jacobians(robot, actuators, q, stride):
    n = actuators.shape[0]
    at = np.unique(np.concatenate([np.arange(0, n, stride), [n - 1]])).astype(np.int64)
    a, guess = actuators[at], q[at]
    base, _ = robot.compute_tip_and_axis_from_actuators(a, guess)
    coarse = np.empty((at.size, 3, 5))
    for m in range(5):
        shifted = a.copy()
        shifted[:, m] += FD_STEP
        tip, _ = robot.compute_tip_and_axis_from_actuators(shifted, guess)
        coarse[:, :, m] = (tip - base) / FD_STEP
    return at, coarse


@njit(cache=True, nogil=True)
def _interpolate(coarse, at, n):
    """Rows of `coarse` (taken at samples `at`, increasing, first 0, last n - 1) at 0..n-1."""
    out = np.empty((n, 3, 5))
    for k in range(n):
        _jacobian_at(coarse, at, k, out[k])
    return out


@njit(cache=True, nogil=True, inline="always")
def _jacobian_at(coarse, at, k, out):
    """The Jacobian at sample k, linear between the coarse samples (stride at[1] - at[0])."""
    c = min(k // max(at[1] - at[0], 1), at.size - 2) if at.size > 1 else 0
    if at.size == 1:
        out[:, :] = coarse[0]
        return
    w = (k - at[c]) / (at[c + 1] - at[c])
    for r in range(3):
        for m in range(5):
            out[r, m] = coarse[c, r, m] * (1.0 - w) + coarse[c + 1, r, m] * w


@njit(cache=True, nogil=True)
def _fits(plan, speed, up, coarse, at, j0, i, j, dt, tol2, lower, upper, vmax, amax, scratch):
    """Does the cubic from sample i to j keep every sample within tolerance and limits?

    Its ends are the printed values of samples i and j (`printed_actuators`, rounded here: only
    the ends of a candidate are ever printed). The Jacobians `coarse` are at samples j0 + at
    (`_jacobian_at`; `jac` is scratch). Seven probe samples first: a long failing candidate
    usually fails at its middle, so the exhaustive loop runs mostly for the ones that fit.
    """
    h = (j - i) * dt
    c2, c3, e, p0, v0 = scratch[0, 0], scratch[0, 1], scratch[0, 2], scratch[0, 3], scratch[0, 4]
    jac = scratch[1]
    for m in range(5):
        p0[m] = np.rint(plan[i, m] * up[m]) / up[m]
        v0[m] = np.rint(speed[i, m] * up[m]) / up[m]
        dp = np.rint(plan[j, m] * up[m]) / up[m] - p0[m]
        v1 = np.rint(speed[j, m] * up[m]) / up[m]
        c2[m] = (3.0 * dp - (2.0 * v0[m] + v1) * h) / (h * h)
        c3[m] = (-2.0 * dp + (v0[m] + v1) * h) / (h * h * h)
    n = j - i
    for phase in range(2):
        count = 7 if phase == 0 else n + 1
        for c in range(count):
            k = i + (n * PROBES[c]) // 8 if phase == 0 else i + c
            t = (k - i) * dt
            for m in range(5):
                p = p0[m] + v0[m] * t + c2[m] * t * t + c3[m] * t * t * t
                v = v0[m] + 2.0 * c2[m] * t + 3.0 * c3[m] * t * t
                a = 2.0 * c2[m] + 6.0 * c3[m] * t
                if p < lower[m] or p > upper[m] or abs(v) > vmax[m] or abs(a) > amax[m]:
                    return False
                e[m] = p - plan[k, m]
            _jacobian_at(coarse, at, k - j0, jac)
            d2 = 0.0
            for r in range(3):
                d = 0.0
                for m in range(5):
                    d += jac[r, m] * e[m]
                d2 += d * d
            if d2 > tol2:
                return False
    return True


@njit(cache=True, nogil=True)
def _longest_segments(
    plan, speed, up, coarse, at, j0, start, stop, next_mandatory, max_steps, dt, tol2,
    lower, upper, vmax, amax, out,
):  # fmt: skip
    """Boundaries from `start` while below `stop` into `out`; returns (count, last boundary)."""
    count = 0
    i = start
    last = plan.shape[0] - 1
    scratch = np.empty((2, 5, 5))  # c2, c3, error, p(i), v(i) (rows of [0]); 3 x 5 Jacobian
    while i < stop and i < last:
        hi = min(i + max_steps, next_mandatory[i + 1])
        j = hi
        while j > i + 1 and not _fits(
            plan, speed, up, coarse, at, j0, i, j, dt, tol2, lower, upper, vmax, amax, scratch
        ):
            j -= 1
        out[count] = j
        count += 1
        i = j
    return count, i


def select_boundaries(
    robot: HybridRobot,
    trajectory: Trajectory,
    force_setpoint_N: FloatArray,
    *,
    tolerance_m: float,
    max_segment_s: float,
    rule: str = "longest",
) -> SegmentPlan:
    """The boundaries of the program's PVT segments (see the module docstring).

    Args:
        robot: The robot (forward kinematics, limits).
        trajectory: The planned trajectory.
        force_setpoint_N: The force setpoint at each servo sample (its changes are boundaries) [N].
        tolerance_m: Largest tool-tip distance from the plan at any servo sample [m].
        max_segment_s: Longest segment (the dialect's maximum, or the fixed step) [s].
        rule: "longest" or "fixed".
    """
    dt = float(trajectory.t_s[1] - trajectory.t_s[0])
    max_steps = max(1, int(np.floor(max_segment_s / dt + 1e-9)))
    rest = find_rest(robot, trajectory)
    mandatory = find_mandatory_boundaries(robot, trajectory, force_setpoint_N, rest)
    n = trajectory.t_s.size
    if rule == "fixed":
        marks = np.zeros(n, dtype=bool)
        marks[::max_steps] = True
        bounds = np.flatnonzero(marks | mandatory)
    else:
        bounds = _search(robot, trajectory, mandatory, max_steps, dt, tolerance_m)
    plan = refine_boundaries(robot, trajectory, bounds, tolerance_m)
    return dataclasses.replace(plan, rest=rest)


def _search(robot, trajectory, mandatory, max_steps, dt, tolerance_m):
    n = trajectory.t_s.size
    following = np.where(mandatory, np.arange(n), n - 1)
    next_mandatory = np.minimum.accumulate(following[::-1])[::-1].astype(np.int64)
    g = robot.geometry
    limits = (
        g.actuator_lower,
        g.actuator_upper,
        g.actuator_velocity_limit,
        g.actuator_acceleration_limit,
    )
    tol2 = ((tolerance_m - PLAN_TABLE_RESOLUTION_M) * (1.0 - LINEARIZATION_MARGIN)) ** 2
    plan = np.ascontiguousarray(trajectory.actuators)
    speed = np.ascontiguousarray(trajectory.actuator_velocity)
    parts = [np.zeros(1, dtype=np.int64)]
    i = 0
    for chunk_start in range(0, n - 1, CHUNK_SAMPLES):
        if i >= n - 1:
            break
        chunk_stop = min(chunk_start + CHUNK_SAMPLES, n - 1)
        j0 = i
        j1 = min(chunk_stop + max_steps + 1, n)
        at, coarse = _coarse_jacobians(robot, plan[j0:j1], trajectory.q[j0:j1], JACOBIAN_STRIDE)
        out = np.empty(j1 - j0, dtype=np.int64)
        count, i = _longest_segments(
            plan, speed, PRINT_SCALE, coarse, at, j0, i, chunk_stop, next_mandatory, max_steps,
            dt, tol2,
            *limits, out,
        )  # fmt: skip
        parts.append(out[:count])
    return np.concatenate(parts)


def refine_boundaries(
    robot: HybridRobot,
    trajectory: Trajectory,
    bounds: NDArray[np.intp],
    tolerance_m: float,
) -> SegmentPlan:
    """Halve the segments whose cubic leaves the planned tip path by too much.

    Too much: more than `tolerance_m` less `PLAN_TABLE_RESOLUTION_M` (exact forward kinematics
    at every servo sample); each pass re-checks only the segments it made.
    """
    dt = float(trajectory.t_s[1] - trajectory.t_s[0])
    starts, ends = np.asarray(bounds[:-1]), np.asarray(bounds[1:])
    worst = compute_segment_deviations(robot, trajectory, dt, starts, ends)
    refined = 0
    budget = tolerance_m - PLAN_TABLE_RESOLUTION_M
    while True:
        bad = (worst > budget) & (ends - starts > 1)
        if not np.any(bad):
            merged = np.unique(np.concatenate([starts, ends[-1:]]))
            return SegmentPlan(merged, float(np.max(worst)), refined, np.zeros(0, dtype=bool))
        refined += int(np.count_nonzero(bad))
        middle = (starts[bad] + ends[bad]) // 2
        new_starts = np.concatenate([starts[bad], middle])
        new_ends = np.concatenate([middle, ends[bad]])
        new_worst = compute_segment_deviations(robot, trajectory, dt, new_starts, new_ends)
        starts = np.concatenate([starts[~bad], new_starts])
        ends = np.concatenate([ends[~bad], new_ends])
        worst = np.concatenate([worst[~bad], new_worst])
        order = np.argsort(starts, kind="stable")
        starts, ends, worst = starts[order], ends[order], worst[order]


REFINE_CHUNK_SAMPLES = 1 << 18


def _ramps(counts: NDArray[np.intp]) -> NDArray[np.intp]:
    """0, 1, .., c - 1 for each count c, one after another."""
    offsets = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(offsets.size) - offsets


def compute_segment_deviations(
    robot: HybridRobot,
    trajectory: Trajectory,
    dt: float,
    starts: NDArray[np.intp],
    ends: NDArray[np.intp],
) -> FloatArray:
    """Largest exact tip distance from the plan of each segment's cubic at its samples [m]."""
    worst = np.zeros(starts.size)
    counts = ends - starts + 1
    group = np.cumsum(counts) // REFINE_CHUNK_SAMPLES
    edges = np.concatenate([[0], np.flatnonzero(np.diff(group)) + 1, [starts.size]])
    for first, last in itertools.pairwise(edges.tolist()):
        s, e = starts[first:last], ends[first:last]
        position, speed = trajectory.actuators, trajectory.actuator_velocity
        cubic, _, _ = sample_cubics(
            printed_actuators(position[s]),
            printed_actuators(speed[s]),
            printed_actuators(position[e]),
            printed_actuators(speed[e]),
            (e - s) * dt,
            e - s,
            0,
        )
        index = np.repeat(s, e - s + 1) + _ramps(e - s + 1)
        tips, _ = robot.compute_tip_and_axis_from_actuators(cubic, trajectory.q[index])
        deviation = np.linalg.norm(tips - trajectory.tip_position_m[index], axis=1)
        offsets = np.concatenate([[0], np.cumsum(e - s + 1)[:-1]])
        worst[first:last] = np.maximum.reduceat(deviation, offsets)
    return worst


@njit(cache=True, nogil=True)
def sample_cubics(p0, v0, p1, v1, duration, steps, offset):
    """Each segment's cubic at t_k = (k + offset) T / n, k = 0..n - offset (n = its steps).

    offset 0: every sample from the start to the end; offset 1: the start left out. Returns
    positions, velocities and accelerations, the segments' samples one after another.
    """
    total = 0
    for s in range(duration.size):
        total += steps[s] + 1 - offset
    axes = p0.shape[1]
    p, v, a = np.empty((total, axes)), np.empty((total, axes)), np.empty((total, axes))
    row = 0
    for s in range(duration.size):
        h, n = duration[s], steps[s] + 1 - offset
        for m in range(axes):
            dp = p1[s, m] - p0[s, m]
            c2 = (3.0 * dp - (2.0 * v0[s, m] + v1[s, m]) * h) / (h * h)
            c3 = (-2.0 * dp + (v0[s, m] + v1[s, m]) * h) / (h * h * h)
            for k in range(n):
                t = (k + offset) * h / steps[s]
                p[row + k, m] = p0[s, m] + v0[s, m] * t + c2 * t * t + c3 * t * t * t
                v[row + k, m] = v0[s, m] + 2.0 * c2 * t + 3.0 * c3 * t * t
                a[row + k, m] = 2.0 * c2 + 6.0 * c3 * t
        row += n
    return p, v, a
