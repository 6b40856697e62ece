"""`polishplan check-program`: read a motion program back and verify it.

The syntax is checked against the rules of `../shared/reference/pmac_motion_program.md`; each
PVT segment is re-interpolated at 1 ms as the cubic the controller runs; the forward kinematics
of the robot gives the tool pose; limits, continuity (acceleration kinks at boundaries) and,
when the run's `trajectory.csv` lies beside the program, the deviation from the planned tool
path are reported. Every problem names the line.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from process.motion_program import AXES, RESERVED_PROGRAMS, compute_hermite
from process.trajectory_csv import read_trajectory_csv
from robot_description import ForwardKinematicsError, HybridRobot

__all__ = ["ProgramCheck", "ProgramSyntaxError", "check_program"]

NUMBER = r"[+-]?\d+(?:\.\d+)?"
_AXIS_WORD = re.compile(rf"^([UVWAB])({NUMBER})(?::({NUMBER}))?$")
_ASSIGN = re.compile(rf"^M(\d+)==({NUMBER})$")
_MOTOR = re.compile(rf"^#(\d+)->({NUMBER})([UVWAB])$")
_TIMED = re.compile(rf"^(TA|TS|TM)({NUMBER})$")
SAMPLE_S = 1e-3
PATH_TOLERANCE_M = 2e-5
LIMIT_TOLERANCE = 0.01


class ProgramSyntaxError(ValueError):
    """The program breaks a rule of the format (names the line)."""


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


@dataclass
class _Segment:
    line: int
    duration_s: float
    start: np.ndarray
    start_velocity: np.ndarray
    end: np.ndarray
    end_velocity: np.ndarray


def _words(text: str) -> list[str]:
    text = text.strip().upper()
    # "LINEAR TA200" and "PVT10" are words; "#1->1000U" too (no space before "->").
    return text.split()


def _parse(lines: list[str]) -> tuple[list[_Segment], dict[str, Any]]:
    """Parse the program; raises ProgramSyntaxError naming the first bad line."""
    inside = False
    position = np.full(len(AXES), np.nan)
    velocity = np.zeros(len(AXES))
    pvt_time: float | None = None
    mode = None
    segments: list[_Segment] = []
    info: dict[str, Any] = {"programs": [], "force_assignments": 0, "motors": {}}
    for number, raw in enumerate(lines, start=1):
        if "//" in raw:
            raise ProgramSyntaxError(f"line {number}: '//' is not a Turbo PMAC comment (use ';')")
        code = raw.split(";", 1)[0]
        words = _words(code)
        if not words:
            continue
        head = words[0]
        if re.search(r"\d[eE][+-]?\d", code):
            raise ProgramSyntaxError(f"line {number}: number with an exponent in {raw.strip()!r}")
        if re.search(r"(?<![\d])\.\d", code):
            raise ProgramSyntaxError(
                f"line {number}: number without a leading digit in {raw.strip()!r}"
            )
        if head == "CLOSE":
            inside = False
            continue
        if head.startswith("&") and not inside:
            continue
        if head.startswith("#"):
            if inside:
                raise ProgramSyntaxError(f"line {number}: motor setup inside a program buffer")
            match = _MOTOR.match("".join(words))
            if not match or " ->" in code or "- >" in code:
                raise ProgramSyntaxError(f"line {number}: bad motor definition {raw.strip()!r}")
            info["motors"][match.group(3)] = float(match.group(2))
            continue
        if head == "OPEN":
            if len(words) != 3 or words[1] != "PROG" or not words[2].isdigit():
                raise ProgramSyntaxError(
                    f"line {number}: expected 'OPEN PROG n', got {raw.strip()!r}"
                )
            program = int(words[2])
            if not 1 <= program <= 32767 or program in RESERVED_PROGRAMS:
                raise ProgramSyntaxError(
                    f"line {number}: program number {program} must be in 1-32767, not 1000-1003"
                )
            info["programs"].append(program)
            inside = True
            continue
        if not inside:
            raise ProgramSyntaxError(f"line {number}: {head!r} outside OPEN PROG ... CLOSE")
        if re.match(r"^I\d+", head):
            raise ProgramSyntaxError(f"line {number}: a part program must not write I-variables")
        if head in ("CLEAR", "ABS"):
            if len(words) > 1:
                raise ProgramSyntaxError(f"line {number}: unknown word {words[1]!r}")
            continue
        if head == "INC":
            raise ProgramSyntaxError(f"line {number}: INC (incremental) moves are not supported")
        if head == "LINEAR":
            mode = "linear"
            for word in words[1:]:
                if not _TIMED.match(word):
                    raise ProgramSyntaxError(f"line {number}: bad LINEAR modifier {word!r}")
            continue
        if head.startswith("PVT"):
            value = head[3:]
            if not re.fullmatch(NUMBER, value) or not 0.0 < float(value) <= 4095.9998:
                raise ProgramSyntaxError(
                    f"line {number}: PVT time {value!r} must be in (0, 4095.9998] ms"
                )
            mode, pvt_time = "pvt", float(value) * 1e-3
            continue
        if head.startswith("DWELL"):
            if not re.fullmatch(NUMBER, head[5:]) or float(head[5:]) < 0:
                raise ProgramSyntaxError(f"line {number}: bad DWELL {head!r}")
            continue
        if head.startswith("M"):
            if not _ASSIGN.match(head) or len(words) > 1:
                raise ProgramSyntaxError(
                    f"line {number}: expected a synchronous assignment 'M{{n}}=={{value}}', got "
                    f"{raw.strip()!r}"
                )
            info["force_assignments"] += 1
            continue
        # A move line: axis words.
        target = position.copy()
        target_velocity = np.zeros(len(AXES))
        for word in words:
            match = _AXIS_WORD.match(word)
            if not match:
                raise ProgramSyntaxError(f"line {number}: unknown word {word!r}")
            j = AXES.index(match.group(1))
            target[j] = float(match.group(2))
            if match.group(3) is not None:
                if mode != "pvt":
                    raise ProgramSyntaxError(f"line {number}: a velocity outside PVT mode")
                target_velocity[j] = float(match.group(3))
        if mode == "pvt":
            if np.any(np.isnan(position)):
                raise ProgramSyntaxError(
                    f"line {number}: PVT move before every axis has a known position"
                )
            assert pvt_time is not None
            target = np.where(np.isnan(target), position, target)
            segments.append(
                _Segment(
                    number, pvt_time, position.copy(), velocity.copy(), target, target_velocity
                )
            )
            velocity = target_velocity
        elif mode == "linear":
            velocity = np.zeros(len(AXES))
        else:
            raise ProgramSyntaxError(f"line {number}: a move before LINEAR or PVT{{ms}}")
        position = target
    if inside:
        raise ProgramSyntaxError("the last program buffer is not closed (missing CLOSE)")
    return segments, info


def _to_si(values: np.ndarray) -> np.ndarray:
    out = values.copy()
    out[..., :3] *= 1e-3
    out[..., 3:] = np.radians(out[..., 3:])
    return out


def check_program(
    path: str | Path, robot: HybridRobot | None = None, trajectory_csv: str | Path | None = None
) -> ProgramCheck:
    """Check a program file. Syntax errors, limit violations, kinks and path deviation become
    errors naming the line; a stale sha256 (a hand-edited program) is a warning.

    Raises:
        ProgramSyntaxError: only for a missing file (syntax problems are reported in errors).
    """
    path = Path(path)
    if not path.is_file():
        raise ProgramSyntaxError(f"{path}: no such program file")
    robot = HybridRobot() if robot is None else robot
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    result = ProgramCheck()
    header = [line for line in lines if line.startswith(";")]
    body_start = next((i for i, line in enumerate(lines) if not line.startswith(";")), len(lines))
    body = "\n".join(lines[body_start:]) + "\n"
    stated = next((h.split(":", 1)[1].strip() for h in header if "sha256" in h), None)
    if stated is None:
        result.warnings.append("no sha256 in the header")
    elif stated != hashlib.sha256(body.encode()).hexdigest():
        result.warnings.append("the body's sha256 differs from the header's (edited by hand?)")
    try:
        segments, info = _parse(lines)
    except ProgramSyntaxError as exc:
        result.errors.append(str(exc))
        result.syntax_error = True
        return result
    result.figures.update(info)
    result.figures["pvt_segments"] = len(segments)
    if not segments:
        result.errors.append("no PVT segment to check")
        return result

    # Re-interpolate every segment at 1 ms (the end point of each included).
    owners, taus = [], []
    for k, seg in enumerate(segments):
        n = max(round(seg.duration_s / SAMPLE_S), 1)
        taus.append(np.arange(1, n + 1) * seg.duration_s / n)
        owners.append(np.full(n, k))
    owner, tau = np.concatenate(owners), np.concatenate(taus)
    # The segments' boundary data, one row per segment, used for samples and kinks alike.
    ends = tuple(
        np.array([getattr(seg, f) for seg in segments])
        for f in ("start", "start_velocity", "end", "end_velocity")
    )
    durations = np.array([seg.duration_s for seg in segments])
    p, v, a = compute_hermite(*(x[owner] for x in ends), durations[owner], tau)
    p, v, a = _to_si(p), _to_si(v), _to_si(a)
    t = np.cumsum(np.concatenate([[0.0], durations]))[owner] + tau
    line_of = np.array([s.line for s in segments])[owner]

    g = robot.geometry
    labels = ("leg 1", "leg 2", "leg 3", "wrist_1", "wrist_2")
    for values, bound, kind, units in (
        (v, g.actuator_velocity_limit, "speed", ("m/s",) * 3 + ("rad/s",) * 2),
        (a, g.actuator_acceleration_limit, "acceleration", ("m/s^2",) * 3 + ("rad/s^2",) * 2),
    ):
        ratio = np.abs(values) / bound
        if np.any(ratio > 1.0 + LIMIT_TOLERANCE):
            i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            result.errors.append(
                f"line {line_of[i]}: {labels[j]} {kind} {values[i, j]:.5g} {units[j]} exceeds "
                f"its limit {bound[j]:.5g} {units[j]} by {ratio[i, j] - 1:.1%}"
            )
    # Kinks: the acceleration jumps at a boundary by more than a whole limit.
    _, _, a_end = compute_hermite(*ends, durations, durations)
    _, _, a_start = compute_hermite(*ends, durations, np.zeros(len(segments)))
    jump = np.abs(_to_si(a_start[1:]) - _to_si(a_end[:-1])) / g.actuator_acceleration_limit
    if jump.size and np.max(jump) > 1.0:
        k, j = np.unravel_index(int(np.argmax(jump)), jump.shape)
        result.errors.append(
            f"line {segments[k + 1].line}: {labels[j]} acceleration jumps by "
            f"{jump[k, j]:.1f} x its limit at the segment boundary (a jump in the motion)"
        )
    # Position limits through the forward kinematics.
    try:
        q = robot.compute_joints_from_actuators(p)
    except ForwardKinematicsError as exc:
        result.errors.append(f"leg lengths that no pose has: {exc}")
        return result
    violations = robot.find_limit_violations(q, p)
    for violation in violations:
        result.errors.append(f"line {line_of[violation.index]}: {violation.describe()}")
    pose = robot.compute_tool_pose(q)
    result.figures["duration_s"] = float(t[-1])
    result.figures["limit_usage"] = robot.compute_limit_usage(q, p)
    result.figures["peak_speed_usage"] = float(np.max(np.abs(v) / g.actuator_velocity_limit))
    result.figures["peak_acceleration_usage"] = float(
        np.max(np.abs(a) / g.actuator_acceleration_limit)
    )

    csv = Path(trajectory_csv) if trajectory_csv else path.with_name("trajectory.csv")
    if csv.is_file():
        planned = read_trajectory_csv(csv)
        planned_t = planned["t_s"]
        tips = np.column_stack([planned[c] for c in ("x_m", "y_m", "z_m")])
        at = np.clip(np.round(t / (planned_t[1] - planned_t[0])).astype(int), 0, planned_t.size - 1)
        deviation = np.linalg.norm(pose.tip_position_m - tips[at], axis=1)
        worst = int(np.argmax(deviation))
        result.figures["max_tip_deviation_m"] = float(deviation[worst])
        if deviation[worst] > PATH_TOLERANCE_M:
            result.errors.append(
                f"line {line_of[worst]}: the tool tip is {deviation[worst] * 1e3:.4f} mm from "
                f"the planned path in {csv.name} (allowed {PATH_TOLERANCE_M * 1e3:.2f} mm)"
            )
    else:
        result.warnings.append("no trajectory.csv beside the program: path deviation not checked")
    return result
