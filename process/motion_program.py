"""Export the trajectory as a Turbo PMAC motion program (shared `pmac_motion_program.md`).

Joint space: legs on U, V, W in mm, wrist on A, B in degrees. The program first moves to the
trajectory's first point with a timed LINEAR move, dwells, then runs the whole trajectory as PVT
segments (positions and velocities at segment boundaries; the controller interpolates each
segment as the cubic through (p0, v0) -> (p1, v1)). Boundaries fall every `segment_time_ms` and
at every rest point; a segment whose cubic would leave the planned tool path by more than the
tolerance is halved until it does not. The force setpoint is an M-variable assigned
synchronously (`M500==...`) at the boundary where it changes. Long jobs are split into several
PROG numbers at rest points.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner import Trajectory
from process.exceptions import JobError
from process.fixed_point import format_lines
from robot_description import HybridRobot

__all__ = [
    "AXES",
    "ExportSettings",
    "ProgramExport",
    "build_motion_program",
    "compute_hermite",
]

FloatArray = NDArray[np.float64]
AXES = ("U", "V", "W", "A", "B")
GENERATOR = "polishplan 0.1.0"
RESERVED_PROGRAMS = range(1000, 1004)


@dataclass(frozen=True, kw_only=True)
class ExportSettings:
    """Attributes:
    program_number: First PROG number (1-32767, not 1000-1003).
    coordinate_system: &n of the program.
    counts_per_mm: Motor counts per mm of the legs.
    counts_per_degree: Motor counts per degree of the wrist.
    force_variable: M-variable that carries the force setpoint [N].
    segment_time_ms: Longest PVT segment [ms].
    lines_per_program: Most move lines in one PROG before splitting at a rest point.
    approach_time_ms: Duration of the timed move to the first point [ms].
    path_tolerance_m: Largest tool-tip deviation of the PVT cubics from the plan [m].
    """

    program_number: int = 101
    coordinate_system: int = 1
    counts_per_mm: float = 1000.0
    counts_per_degree: float = 100.0
    force_variable: int = 500
    segment_time_ms: int = 20
    lines_per_program: int = 20000
    approach_time_ms: int = 3000
    path_tolerance_m: float = 2e-5

    def __post_init__(self) -> None:
        checks = (
            ("program_number", 1, 32767),
            ("coordinate_system", 1, 16),
            ("force_variable", 0, 8191),
            ("segment_time_ms", 1, 4095),
            ("lines_per_program", 10, 10**7),
            ("approach_time_ms", 1, 10**6),
        )
        for key, low, high in checks:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise JobError(
                    f"export.{key} = {value!r}: must be a whole number in [{low}, {high}]"
                )
        if self.program_number in RESERVED_PROGRAMS:
            raise JobError(
                f"export.program_number = {self.program_number}: 1000-1003 are the controller's "
                "G/M/T/D-code subroutines"
            )
        for key in ("counts_per_mm", "counts_per_degree"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise JobError(f"export.{key} = {value!r}: must be > 0 [counts]")
        tol = self.path_tolerance_m
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol <= 1e-3:
            raise JobError(f"export.path_tolerance_m = {tol!r}: must be in (0, 0.001] [m]")


@dataclass(frozen=True)
class ProgramExport:
    """The program text and what the exporter measured."""

    text: str
    programs: tuple[int, ...]
    segments: int
    max_tip_deviation_m: float
    body_sha256: str

    @property
    def report(self) -> dict[str, Any]:
        """The figures for report.json."""
        return {
            "programs": list(self.programs),
            "pvt_segments": self.segments,
            "max_tip_deviation_m": self.max_tip_deviation_m,
            "sha256": self.body_sha256,
        }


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


def _to_user(actuators: FloatArray) -> FloatArray:
    """m, rad -> mm, deg."""
    out = np.asarray(actuators, dtype=float).copy()
    out[..., :3] *= 1e3
    out[..., 3:] = np.degrees(out[..., 3:])
    return out


def _boundaries(trajectory: Trajectory, steps: int, rest: NDArray[np.bool_]) -> list[int]:
    """Sample indices of the segment boundaries: every `steps` samples and at rest points."""
    n = trajectory.t_s.size
    marks = set(range(0, n, steps)) | {n - 1}
    marks |= set(np.flatnonzero(rest).tolist())
    return sorted(marks)


def _refine(
    robot: HybridRobot,
    trajectory: Trajectory,
    bounds: list[int],
    tolerance: float,
) -> tuple[list[int], float]:
    """Halve the segments whose cubic leaves the planned tip path by more than `tolerance`.

    Each pass re-interpolates only the segments it made (every sample of each, by FK).
    """
    starts, ends = np.array(bounds[:-1]), np.array(bounds[1:])
    worst = _segment_deviations(robot, trajectory, starts, ends)
    while True:
        bad = (worst > tolerance) & (ends - starts > 1)
        if not np.any(bad):
            return sorted({*starts.tolist(), int(ends[-1])}), float(np.max(worst))
        middle = (starts[bad] + ends[bad]) // 2
        new_starts = np.concatenate([starts[bad], middle])
        new_ends = np.concatenate([middle, ends[bad]])
        new_worst = _segment_deviations(robot, trajectory, new_starts, new_ends)
        starts = np.concatenate([starts[~bad], new_starts])
        ends = np.concatenate([ends[~bad], new_ends])
        worst = np.concatenate([worst[~bad], new_worst])
        order = np.argsort(starts, kind="stable")
        starts, ends, worst = starts[order], ends[order], worst[order]


REFINE_CHUNK_SAMPLES = 1 << 16


def _segment_deviations(
    robot: HybridRobot, trajectory: Trajectory, starts: NDArray[np.intp], ends: NDArray[np.intp]
) -> FloatArray:
    """Largest tip distance from the plan of each segment's cubic at its servo samples [m]."""
    a, v = trajectory.actuators, trajectory.actuator_velocity
    dt = float(trajectory.t_s[1] - trajectory.t_s[0])
    worst = np.zeros(starts.size)
    counts = ends - starts + 1
    # Groups of whole segments of about REFINE_CHUNK_SAMPLES samples each.
    group = np.cumsum(counts) // REFINE_CHUNK_SAMPLES
    edges = np.concatenate([[0], np.flatnonzero(np.diff(group)) + 1, [starts.size]])
    for first, last in itertools.pairwise(edges.tolist()):
        s, e, c = starts[first:last], ends[first:last], counts[first:last]
        owner = np.repeat(np.arange(s.size), c)
        offsets = np.concatenate([[0], np.cumsum(c)[:-1]])
        local = np.arange(owner.size) - offsets[owner]
        index = s[owner] + local
        cubic, _, _ = compute_hermite(
            a[s[owner]], v[s[owner]], a[e[owner]], v[e[owner]], ((e - s) * dt)[owner], local * dt
        )
        tips, _ = robot.compute_tip_and_axis_from_actuators(cubic, trajectory.q[index])
        deviation = np.linalg.norm(tips - trajectory.tip_position_m[index], axis=1)
        worst[first:last] = np.maximum.reduceat(deviation, offsets)
    return worst


def _program_splits(bounds: list[int], rest: NDArray[np.bool_], limit: int) -> set[int]:
    """Move indices (k: the move from bounds[k] to bounds[k + 1]) that start a new program.

    Programs start and end at rest points; each holds as many whole stretches between rest
    points as fit in `limit` move lines.

    Raises:
        JobError: One stretch between neighbouring rest points needs more than `limit` lines.
    """
    starts = [k for k in range(len(bounds) - 1) if rest[bounds[k]]]
    if not starts or starts[0] != 0:
        starts = [0, *starts]
    edges = [*starts, len(bounds) - 1]
    stretches = np.diff(edges)
    if stretches.size and int(np.max(stretches)) > limit:
        longest = int(np.max(stretches))
        raise JobError(
            f"export.lines_per_program = {limit}: a stretch between rest points needs "
            f"{longest} lines; raise it, or set path.rest_between_passes = true for a rest "
            "point (and a program split) after every pass"
        )
    splits: set[int] = set()
    count = 0
    for start, size in zip(starts, stretches.tolist(), strict=True):
        if count and count + size > limit:
            splits.add(start)
            count = 0
        count += size
    return splits


def _format_moves(
    trajectory: Trajectory, index: NDArray[np.intp], decimals: tuple[int, ...]
) -> list[str]:
    """The PVT move lines "U<p>:<v> V... B<p>:<v>" at the samples `index` (mm, deg).

    Values that print as zero print without a sign (as `_number` does).
    """
    p = _to_user(trajectory.actuators[index])
    v = _to_user(trajectory.actuator_velocity[index])
    columns = np.empty((index.size, 2 * len(AXES)))
    columns[:, 0::2], columns[:, 1::2] = p, v
    digits = np.repeat(decimals, 2)
    columns[np.rint(columns * 10.0**digits) == 0.0] = 0.0
    prefixes = [part for j, axis in enumerate(AXES) for part in ((" " if j else "") + axis, ":")]
    return format_lines(columns, digits, prefixes)


def _number(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    return "0." + "0" * decimals if text == "-0." + "0" * decimals else text


def build_motion_program(
    robot: HybridRobot,
    trajectory: Trajectory,
    force_setpoint_N: FloatArray,
    settings: ExportSettings | None = None,
    *,
    job_name: str = "job",
    now: _dt.datetime | None = None,
) -> ProgramExport:
    """The program text for `trajectory` with the force setpoint per sample.

    Raises:
        JobError: A stretch between rest points needs more lines than `lines_per_program`.
    """
    settings = ExportSettings() if settings is None else settings
    dt = float(trajectory.t_s[1] - trajectory.t_s[0])
    steps = max(1, round(settings.segment_time_ms * 1e-3 / dt))
    speed = np.abs(trajectory.actuator_velocity) / robot.geometry.actuator_velocity_limit
    rest = np.max(speed, axis=1) < 1e-6
    rest[0] = rest[-1] = True
    force = np.asarray(force_setpoint_N, dtype=float)
    changes = np.flatnonzero(np.diff(force) != 0.0) + 1
    bounds = _boundaries(trajectory, steps, rest)
    bounds = sorted(set(bounds) | set(changes.tolist()))
    bounds, deviation = _refine(robot, trajectory, bounds, settings.path_tolerance_m)

    decimals = (4, 4, 4, 5, 5)
    mvar = settings.force_variable
    move_text = _format_moves(trajectory, np.array(bounds[1:]), decimals)

    def move(i: int) -> str:
        return move_text[i]

    # Split into programs at rest points: each program as many whole stretches between rest
    # points as fit in `lines_per_program` move lines.
    splits = _program_splits(bounds, rest, settings.lines_per_program)
    parts: list[list[str]] = [[]]
    current_time = None
    current_force = float(force[0])
    for k in range(1, len(bounds)):
        i0, i1 = bounds[k - 1], bounds[k]
        if k - 1 in splits:
            parts.append([])
            current_time = None
        lines = parts[-1]
        if float(force[i0]) != current_force or (k - 1 in splits):
            current_force = float(force[i0])
            lines.append(f"M{mvar}=={_number(current_force, 4)}")
        duration_ms = (i1 - i0) * dt * 1e3
        if duration_ms != current_time:
            lines.append(f"PVT{_number(duration_ms, 4).rstrip('0').rstrip('.')}")
            current_time = duration_ms
        lines.append(move(k - 1))

    body: list[str] = ["CLOSE", f"&{settings.coordinate_system}"]
    for j, axis in enumerate(AXES):
        scale = settings.counts_per_mm if j < 3 else settings.counts_per_degree
        body.append(f"#{j + 1}->{_number(scale, 4).rstrip('0').rstrip('.')}{axis}")
    numbers = []
    for p, lines in enumerate(parts):
        number = settings.program_number + p
        if number in RESERVED_PROGRAMS:
            number += len(RESERVED_PROGRAMS)
        numbers.append(number)
        body += [f"OPEN PROG {number}", "CLEAR", "ABS"]
        if p == 0:
            user_p = _to_user(trajectory.actuators[:1])
            first = " ".join(
                f"{axis}{_number(user_p[0, j], decimals[j])}" for j, axis in enumerate(AXES)
            )
            body += [
                f"M{mvar}==0.0000",
                f"LINEAR TA200 TS50 TM{settings.approach_time_ms}",
                first,
                "DWELL500",
            ]
        body += lines
        if p == len(parts) - 1:
            body.append(f"M{mvar}==0.0000")
        body += ["DWELL0", "CLOSE"]
    body_text = "\n".join(body) + "\n"
    sha = hashlib.sha256(body_text.encode()).hexdigest()
    segments = len(bounds) - 1
    stamp = (now or _dt.datetime.now(_dt.UTC)).strftime("%Y-%m-%dT%H:%M:%SZ")
    header = [
        f"; generator: {GENERATOR}",
        f"; date: {stamp}",
        f"; job: {job_name}",
        f"; robot: {robot.geometry.name}",
        "; axes: U V W = legs 1 2 3 [mm, mm/s]; A B = wrist_1 wrist_2 [deg, deg/s]",
        f"; scale: {settings.counts_per_mm:g} counts/mm, {settings.counts_per_degree:g} counts/deg",
        f"; force setpoint: M{mvar} [N], set synchronously at segment boundaries",
        f"; segments: {segments} PVT, at most {settings.segment_time_ms} ms",
        f"; programs: {' '.join(str(n) for n in numbers)} (run: "
        + ", then ".join(f"&{settings.coordinate_system} B{n} R" for n in numbers)
        + ")",
        f"; max tool-tip deviation of the PVT cubics from the plan: {deviation * 1e3:.5f} mm",
        f"; sha256 of the body: {sha}",
    ]
    text = "\n".join(header) + "\n" + body_text
    if math.isnan(deviation):
        raise JobError("export: the PVT cubics could not be checked against the plan")
    return ProgramExport(text, tuple(numbers), segments, deviation, sha)
