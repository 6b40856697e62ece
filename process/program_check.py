"""`polishplan check-program`: read a motion program back and verify it.

Both dialects (from the header, or `dialect=`). The header gives the tolerance, the axis map and
scale, the coordinate system, the force variable and its limit; the body must agree with it and
with its sha256 (of every line but its own). The statements are run as the controller would
(`process._program_interpreter`), every PVT segment re-interpolated at 1 ms
(`process._program_samples`) and checked against the robot's limits through the forward
kinematics. With the run beside the program (`trajectory.csv`, `force.csv`, or the Parquet
tables of a long job: `trajectory.parquet`, `force.parquet`), the tool tip must
stay within the tolerance of the planned path and the force setpoint must equal the planned one
over every segment. Every problem names the line; anything that cannot be parsed is a
`syntax_error` (exit 2), a valid program that breaks a rule an error (exit 1).
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from process._csv_numbers import read_fixed_point_columns
from process._program_interpreter import Interpretation, interpret
from process._program_samples import check_samples
from process.dialects import DIALECTS, ProgramSyntaxError, check_characters
from process.motion_program import ACTUATOR_NAMES, rotary_buffer_size
from process.tables import TableError, read_table_columns
from robot_description import HybridRobot

__all__ = ["ProgramCheck", "ProgramSyntaxError", "check_program"]

MAX_PROGRAM_BYTES = 1 << 30
_HEADER = re.compile(r"^(?:;|//)\s*([a-z0-9 -]+):\s*(.*)$")
_AXIS = re.compile(r"([UVWAB])=(\w+)\[(mm|deg)\]")
_MOTOR = re.compile(r"#(\d+)->(\d+(?:\.\d+)?)([UVWAB])")
_FIRST_NUMBER = re.compile(r"[+-]?\d+(?:\.\d+)?")
UNIT_TO_SI = {"mm": 1e-3, "deg": math.pi / 180.0}
FORCE_TOLERANCE_N = 1e-4  # both the program and force.csv print the setpoint to 0.1 mN


@dataclass
class ProgramCheck:
    """What the check found."""

    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    syntax_error: bool = False

    @property
    def valid(self) -> bool:
        """True when there is no error."""
        return not self.errors


@dataclass(frozen=True)
class _Header:
    values: dict[str, tuple[int, str]]  # key: (line, value)
    sha_line: int | None

    def get(self, key: str) -> tuple[int, str]:
        if key not in self.values:
            raise ProgramSyntaxError(f"header: no '{key}:' line (a program polishplan exported?)")
        return self.values[key]


def _read_header(lines: list[str]) -> _Header:
    values: dict[str, tuple[int, str]] = {}
    sha_line = None
    for number, raw in enumerate(lines, start=1):
        if not raw.startswith((";", "//")):
            break
        match = _HEADER.match(raw)
        if match:
            values.setdefault(match.group(1), (number, match.group(2).strip()))
            if match.group(1) == "sha256":
                sha_line = number
    return _Header(values, sha_line)


def _header_number(header: _Header, key: str, unit: str) -> float:
    line, text = header.get(key)
    match = _FIRST_NUMBER.match(text.removeprefix("M"))
    if not match or not math.isfinite(float(match.group())):
        raise ProgramSyntaxError(
            f"line {line}: header '{key}' = {text!r}: expected a number [{unit}]"
        )
    return float(match.group())


def _axis_map(header: _Header) -> tuple[tuple[str, ...], np.ndarray]:
    """Axis letters in actuator order and their user-unit-to-SI factors, from the header."""
    line, text = header.get("axes")
    found = {name: (axis, unit) for axis, name, unit in _AXIS.findall(text)}
    letters = [axis for axis, _, _ in _AXIS.findall(text)]
    if sorted(found) != sorted(ACTUATOR_NAMES) or len(set(letters)) != len(ACTUATOR_NAMES):
        raise ProgramSyntaxError(
            f"line {line}: header 'axes' = {text!r}: expected each of "
            f"{', '.join(ACTUATOR_NAMES)} once, as LETTER=name[mm|deg]"
        )
    for name in ACTUATOR_NAMES:
        expected = "deg" if name.startswith("wrist") else "mm"
        if found[name][1] != expected:
            raise ProgramSyntaxError(f"line {line}: header 'axes': {name} must be in {expected}")
    axes = tuple(found[name][0] for name in ACTUATOR_NAMES)
    return axes, np.array([UNIT_TO_SI[found[name][1]] for name in ACTUATOR_NAMES])


def check_program(
    path: str | Path,
    robot: HybridRobot | None = None,
    trajectory_csv: str | Path | None = None,
    *,
    dialect: str | None = None,
    tolerance_m: float | None = None,
) -> ProgramCheck:
    """Check a program file (see the module docstring).

    Args:
        path: The program file.
        robot: The robot it is checked against (default: the built-in one).
        trajectory_csv: The run's trajectory.csv or trajectory.parquet (default: the one
            beside the program, if any); force.csv or force.parquet is looked for beside it.
        dialect: "turbo" or "power"; default: the header's.
        tolerance_m: Overrides the header's tolerance [m].

    Raises:
        ProgramSyntaxError: Only for a file that cannot be read (everything else is reported).
    """
    path = Path(path)
    if not path.is_file():
        raise ProgramSyntaxError(f"{path}: no such program file")
    if path.stat().st_size > MAX_PROGRAM_BYTES:
        raise ProgramSyntaxError(f"{path}: larger than {MAX_PROGRAM_BYTES} bytes")
    robot = HybridRobot() if robot is None else robot
    result = ProgramCheck()
    try:
        text = path.read_bytes().decode("ascii", errors="replace")
        check_characters(text)
        _check(text, path, robot, trajectory_csv, dialect, tolerance_m, result)
    except ProgramSyntaxError as exc:
        result.errors.insert(0, str(exc))
        result.syntax_error = True
    return result


def _check(text, path, robot, trajectory_csv, dialect_name, tolerance_m, result) -> None:
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        raise ProgramSyntaxError(f"line {len(lines)}: the last line has no newline (truncated?)")
    header = _read_header(lines)
    name = dialect_name or header.values.get("dialect", (0, ""))[1]
    if name not in DIALECTS:
        name = "power" if lines and lines[0].startswith("//") else "turbo"
        result.warnings.append(f"no known dialect in the header: read as {name}")
    dialect = DIALECTS[name]
    result.figures.update(dialect=name, lines=len(lines))
    # The sha256 first: a mismatch says the file was edited after export.
    if header.sha_line is None:
        result.errors.append("header: no sha256 line")
    else:
        stated = header.values["sha256"][1].split()[0]
        rest = "\n".join(lines[: header.sha_line - 1] + lines[header.sha_line :]) + "\n"
        if stated != hashlib.sha256(rest.encode()).hexdigest():
            result.errors.append(
                f"line {header.sha_line}: the sha256 in the header does not match the file "
                "(edited after export)"
            )
    statements = dialect.read(lines)
    axes, to_si = _axis_map(header)
    force_variable = int(_header_number(header, "force variable", "M-variable number"))
    force_limit = _header_number(header, "force limit", "N")
    if not 0.0 < force_limit <= 1e4:
        raise ProgramSyntaxError(f"header 'force limit' {force_limit!r} N: must be in (0, 1e4] N")
    tolerance = tolerance_m if tolerance_m is not None else _header_number(header, "tolerance", "m")
    if not 0.0 < tolerance <= 1e-2:
        raise ProgramSyntaxError(f"tolerance {tolerance!r} m: must be in (0, 0.01] m")
    result.figures["tolerance_m"] = tolerance
    program = interpret(
        statements,
        axes,
        force_variable=force_variable,
        force_limit_N=force_limit,
        max_segment_ms=dialect.max_segment_ms,
    )
    result.errors += program.errors
    _check_setup(header, program, axes, name, result)
    result.figures["programs"] = program.programs
    result.figures["pvt_segments"] = len(program.segment_line)
    result.figures["force_assignments"] = len(program.assignments)
    if not program.segment_line:
        result.errors.append("no PVT segment to check")
        return
    robot_line, robot_name = header.get("robot")
    if robot_name != _json_string(robot.geometry.name):
        result.errors.append(
            f"line {robot_line}: the program was exported for robot {robot_name}, checked "
            f"against {_json_string(robot.geometry.name)} (--robot)"
        )
    planned_tip = planned_dt = None
    csv = Path(trajectory_csv) if trajectory_csv else _beside(path, "trajectory", result)
    if csv is not None and csv.is_file():
        planned = _read_columns(csv, ("t_s", "x_m", "y_m", "z_m"))
        planned_tip = planned[:, 1:]
        # The mean step: t_s is printed to 0.1 ms, one step of a 1.5 kHz plan is 0.667 ms.
        planned_dt = float(planned[-1, 0] - planned[0, 0]) / (planned.shape[0] - 1)
        _check_duration(program, planned[:, 0], result)
    else:
        result.warnings.append(
            "no trajectory.csv (or .parquet) beside the program: path deviation not checked"
        )
    force_csv = _beside(csv or path, "force", result)
    if force_csv is not None:
        _check_force_plan(program, _read_columns(force_csv, ("t_s", "f_desired_N")), result)
    else:
        result.warnings.append(
            "no force.csv (or .parquet) beside the program: setpoints not checked"
        )
    found = check_samples(
        robot,
        program,
        to_si,
        planned_tip_m=planned_tip,
        planned_dt_s=planned_dt,
        tolerance_m=tolerance,
    )
    result.errors += found.errors
    result.figures.update(
        duration_s=found.duration_s,
        samples=found.samples,
        limit_usage=found.limit_usage,
        peak_speed_usage=found.peak_speed_usage,
        peak_acceleration_usage=found.peak_acceleration_usage,
    )
    if found.max_tip_deviation_m is not None:
        result.figures["max_tip_deviation_m"] = found.max_tip_deviation_m


def _beside(path: Path, stem: str, result: ProgramCheck) -> Path | None:
    """`stem.csv` or `stem.parquet` in `path`'s folder (a run writes one of the two)."""
    found = [p for p in (path.with_name(stem + s) for s in (".csv", ".parquet")) if p.is_file()]
    if len(found) == 2:
        result.warnings.append(
            f"both {stem}.csv and {stem}.parquet beside the program: {stem}.csv checked"
        )
    return found[0] if found else None


def _read_columns(path: Path, names: tuple[str, ...]) -> np.ndarray:
    """Columns of a run's table (N x len(names)), CSV or Parquet (by the suffix).

    `read_fixed_point_columns` takes half of np.loadtxt's time, and a small fraction of the
    general table reader's.

    Raises:
        ProgramSyntaxError: The table lacks a column, holds fewer than two rows or a bad value,
            or is not a readable Parquet file.
    """
    if path.suffix == ".parquet":
        try:
            table = read_table_columns(path, names)
        except TableError as exc:
            raise ProgramSyntaxError(str(exc)) from None
        return _enough_rows(path, np.column_stack([table[n] for n in names]))
    with open(path, encoding="utf-8", errors="replace") as stream:
        header = stream.readline().strip().split(",")
    missing = [n for n in names if n not in header]
    if missing:
        raise ProgramSyntaxError(f"{path}: no column {missing[0]!r} (a table polishplan wrote?)")
    columns = [header.index(n) for n in names]
    values = read_fixed_point_columns(path, columns)
    if values is None:  # not plain fixed point: the general (slower) reader
        try:
            values = np.loadtxt(
                path, delimiter=",", skiprows=1, usecols=columns, dtype=float, ndmin=2
            )
        except ValueError as exc:
            raise ProgramSyntaxError(f"{path}: {exc}") from exc
    return _enough_rows(path, values)


def _enough_rows(path: Path, values: np.ndarray) -> np.ndarray:
    if values.ndim != 2 or values.shape[0] < 2 or not np.all(np.isfinite(values)):
        raise ProgramSyntaxError(f"{path}: fewer than two rows, or a value that is not finite")
    return values


def _json_string(value: str) -> str:
    import json

    return json.dumps(value, ensure_ascii=True)


def _check_setup(header: _Header, program: Interpretation, axes, dialect: str, result) -> None:
    """Coordinate system, motors, buffers and programs against the header."""
    errors = result.errors
    cs_line, cs_text = header.get("coordinate system")
    if not cs_text.isdigit():
        raise ProgramSyntaxError(f"line {cs_line}: header 'coordinate system' = {cs_text!r}")
    cs = int(cs_text)
    for line, n in program.coordinate_systems + [(x[0], x[1]) for x in program.define_rot]:
        if n != cs:
            errors.append(f"line {line}: coordinate system &{n}, the header says &{cs}")
    for line, n in program.point_rot:
        if n != cs:
            errors.append(f"line {line}: coordinate system &{n}, the header says &{cs}")
    motor_line, motor_text = header.get("motors")
    motors = {(int(n), float(s), a) for n, s, a in _MOTOR.findall(motor_text)}
    if any(not 0.0 < s <= 1e9 for _, s, _ in motors):
        raise ProgramSyntaxError(
            f"line {motor_line}: header 'motors' {motor_text!r}: counts per "
            "unit must be in (0, 1e9]"
        )
    for n, _, axis in motors:
        if not 1 <= n <= len(ACTUATOR_NAMES) or axes[n - 1] != axis:
            errors.append(
                f"line {motor_line}: header motor #{n} drives axis {axis}, but motor {n} is "
                f"{ACTUATOR_NAMES[min(max(n, 1), len(ACTUATOR_NAMES)) - 1]} (axis "
                f"{axes[min(max(n, 1), len(axes)) - 1]} in the header's axes)"
            )
    if len(motors) != len(ACTUATOR_NAMES):
        errors.append(f"line {motor_line}: header 'motors' must define motors #1-#5 once each")
    if dialect == "turbo":
        if not program.coordinate_systems:
            errors.append(f"the program addresses no coordinate system (the header says &{cs})")
        body = {(n, s, a) for _, n, s, a in program.motors}
        for line, n, s, a in program.motors:
            if (n, s, a) not in motors:
                errors.append(
                    f"line {line}: motor definition #{n}->{s:g}{a} differs from the header's "
                    f"{motor_text}"
                )
        if body != motors and not any("motor definition" in e for e in errors):
            errors.append(f"the motor definitions differ from the header's {motor_text}")
    mode_line, mode = header.get("mode")
    if mode == "rotary":
        _check_rotary(header, program, dialect, result)
    elif mode == "program":
        programs_line, text = header.get("programs")
        stated = [int(x) for x in text.split("(")[0].split()]
        if stated != program.programs or program.rotary_buffers:
            errors.append(
                f"line {programs_line}: the header lists programs {stated}, the body opens "
                f"{program.programs}" + (" and a rotary buffer" if program.rotary_buffers else "")
            )
    else:
        raise ProgramSyntaxError(f"line {mode_line}: header 'mode' = {mode!r}: program or rotary")


def _check_rotary(header: _Header, program: Interpretation, dialect: str, result) -> None:
    errors = result.errors
    if program.programs or program.rotary_buffers != 1:
        errors.append(
            f"a rotary stream opens one rotary buffer and no PROG; this one opens "
            f"{program.rotary_buffers} and PROG {program.programs}"
        )
    ahead = int(_header_number(header, "rotary lines ahead", "lines"))
    need = rotary_buffer_size(dialect, ahead)
    unit = "bytes" if dialect == "power" else "words"
    if not program.define_rot:
        errors.append("a rotary stream without a rotary buffer definition")
    for line, _, size in program.define_rot:
        if size < need:
            errors.append(
                f"line {line}: a rotary buffer of {size} {unit} is short of the {need} {unit} "
                f"that {ahead} lines ahead need (with margin) by {need - size} {unit}"
            )
    if dialect == "turbo":
        if not program.delete_gather or (
            program.define_rot and program.delete_gather[0] > program.define_rot[0][0]
        ):
            errors.append("DELETE GATHER must come before DEFINE ROT")
        if not program.point_rot:
            errors.append("no '&n B0' before OPEN ROT: the coordinate system runs no rotary buffer")


def _check_duration(program: Interpretation, planned_t: np.ndarray, result) -> None:
    end = program.segment_start_s[-1] + program.segment_duration_s[-1]
    planned = float(planned_t[-1] - planned_t[0])
    # PVT times are printed to 0.1 us (0.05 us rounding each), t_s to 0.1 ms.
    if abs(end - planned) > 5e-8 * len(program.segment_line) + 1e-4:
        result.errors.append(
            f"line {program.segment_line[-1]}: the PVT motion lasts {end:.4f} s, the plan "
            f"{planned:.4f} s (a segment added, removed or retimed?)"
        )


def _check_force_plan(program: Interpretation, force: np.ndarray, result) -> None:
    """Each segment's force setpoint equals the planned one over the whole segment."""
    planned = force[:, 1]
    dt = float(force[-1, 0] - force[0, 0]) / (force.shape[0] - 1)
    start = np.asarray(program.segment_start_s)
    end = start + np.asarray(program.segment_duration_s)
    k0 = np.clip(np.round(start / dt).astype(int), 0, planned.size - 1)
    k1 = np.clip(np.round(end / dt).astype(int), 0, planned.size - 1)
    commanded = np.asarray(program.segment_force_N)
    # reduceat covers k0[i] .. k0[i+1]-1: the segment's own samples when segments abut; the
    # last one ends before its end sample (where the next setpoint may take over).
    planned = planned[: max(int(k1[-1]), int(k0[-1]) + 1)]
    high = np.maximum.reduceat(planned, k0)
    low = np.minimum.reduceat(planned, k0)
    bad = (np.abs(high - commanded) > FORCE_TOLERANCE_N) | (
        np.abs(low - commanded) > FORCE_TOLERANCE_N
    )
    bad &= k1 > k0
    if np.any(bad):
        i = int(np.argmax(bad))
        worst = max(abs(high[i] - commanded[i]), abs(low[i] - commanded[i]))
        result.errors.append(
            f"line {program.segment_line[i]}: force setpoint {commanded[i]:g} N, the plan "
            f"{planned[k0[i]]:g} N here (off by {worst:g} N; {int(np.sum(bad))} segments differ)"
        )
