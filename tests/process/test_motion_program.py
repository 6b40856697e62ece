"""Motion program export and read-back: round trips, and every kind of bad program rejected."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from planner import (
    CircleLineCircleParams,
    FlatPlate,
    SphericalMirror,
    ToolPath,
    build_circle_line_circle,
    plan_polishing,
)
from process.cli import main as polishplan
from process.exceptions import JobError
from process.motion_program import ExportSettings, build_motion_program, compute_hermite
from process.program_check import check_program
from process.trajectory_csv import write_trajectory_csv
from robot_description import HybridRobot

ROBOT = HybridRobot()


@cache
def _planned(kind: str):
    piece = FlatPlate() if kind == "plate" else SphericalMirror()
    path = ToolPath(build_circle_line_circle(CircleLineCircleParams()), piece)
    trajectory = plan_polishing(ROBOT, path).trajectory
    force = np.where(trajectory.mask("polish"), 10.0, 0.0)
    return trajectory, force


def _export(tmp_path: Path, kind: str = "plate", **settings) -> Path:
    trajectory, force = _planned(kind)
    program = build_motion_program(ROBOT, trajectory, force, ExportSettings(**settings))
    (tmp_path / "program.pmc").write_text(program.text)
    write_trajectory_csv(tmp_path / "trajectory.csv", trajectory)
    return tmp_path / "program.pmc"


@pytest.mark.parametrize("kind", ["plate", "mirror"])
def test_export_then_check_round_trip(tmp_path: Path, kind: str) -> None:
    path = _export(tmp_path, kind)
    result = check_program(path, ROBOT)
    assert result.valid, result.errors
    assert result.warnings == []
    assert result.figures["max_tip_deviation_m"] < 2e-5  # 0.02 mm
    assert result.figures["peak_speed_usage"] <= 1.01
    assert polishplan(["check-program", str(path)]) == 0


def test_program_follows_the_format_rules(tmp_path: Path) -> None:
    text = _export(tmp_path).read_text()
    body = [line for line in text.splitlines() if not line.startswith(";")]
    assert not any(re.search(r"\d[eE][+-]?\d|(?<!\d)\.\d|//", line) for line in body)
    assert body[:2] == ["CLOSE", "&1"] and body[-1] == "CLOSE"
    assert [line[6:] for line in body if line.startswith("M500==")] == [
        "0.0000",
        "10.0000",
        "0.0000",
        "0.0000",
    ]
    assert all(re.fullmatch(r"#\d->\d+[UVWAB]", line) for line in body[2:7])
    pvt = [line for line in body if line.startswith("PVT")]
    assert all(0 < float(line[3:]) <= 20 for line in pvt)


def test_long_programs_split_at_rest_points(tmp_path: Path) -> None:
    path = _export(tmp_path, lines_per_program=4300)
    text = path.read_text()
    programs = re.findall(r"OPEN PROG (\d+)", text)
    assert len(programs) >= 2 and programs[0] == "101"
    # Each part ends at rest: the last move line before CLOSE has zero velocities.
    for part in text.split("OPEN PROG ")[1:]:
        moves = [line for line in part.splitlines() if line.startswith("U")]
        speeds = [float(x) for x in re.findall(r":(-?\d+\.\d+)", moves[-1])]
        assert max(abs(s) for s in speeds) < 1e-3
    assert check_program(path, ROBOT).valid


def test_hermite_meets_its_end_conditions() -> None:
    p0, v0, p1, v1 = (
        np.array([1.0, -2.0]),
        np.array([0.5, 0.0]),
        np.array([1.2, -1.0]),
        np.array([0.0, 3.0]),
    )
    p, v, _ = compute_hermite(p0, v0, p1, v1, 0.02, np.array([0.0, 0.02]))
    np.testing.assert_allclose(p, [p0, p1], atol=1e-12)
    np.testing.assert_allclose(v, [v0, v1], atol=1e-9)


def _edit(path: Path, pattern: str, replacement: str) -> int:
    """Replace the first match in the body; returns its 1-based line number."""
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):
        if not line.startswith(";") and re.search(pattern, line):
            lines[i] = re.sub(pattern, replacement, line, count=1)
            path.write_text("\n".join(lines) + "\n")
            return i + 1
    raise AssertionError(pattern)


@pytest.mark.parametrize(
    ("pattern", "replacement", "message"),
    [
        (r"^DWELL500$", "DWELL.5", "without a leading digit"),
        (r"^ABS$", "ABS // absolute", "'//' is not a Turbo PMAC comment"),
        (r"^ABS$", "I5113=10", "must not write I-variables"),
        (r"^PVT20$", "PVT5000", "PVT time"),
        (r"^OPEN PROG 101$", "OPEN PROG 1001", "program number 1001"),
        (r"^CLEAR$", "CLEAR X5", "unknown word"),
    ],
)
def test_syntax_errors_name_the_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], pattern: str, replacement: str, message: str
) -> None:
    path = _export(tmp_path)
    line = _edit(path, pattern, replacement)
    result = check_program(path, ROBOT)
    assert not result.valid
    assert result.errors[0].startswith(f"line {line}:") and message in result.errors[0]
    assert "edited by hand" in result.warnings[0]
    assert polishplan(["check-program", str(path)]) == 2
    assert f"line {line}" in capsys.readouterr().err


def test_limit_violation_names_the_line(tmp_path: Path) -> None:
    path = _export(tmp_path)
    line = _edit(path, r"^(U[-\d.]+):[-\d.]+", r"\1:900.0000")  # a leg at 0.9 m/s
    result = check_program(path, ROBOT)
    assert any(
        e.startswith(f"line {line}:") and "speed" in e and "exceeds" in e for e in result.errors
    )
    assert polishplan(["check-program", str(path)]) == 1


def test_a_jump_is_rejected(tmp_path: Path) -> None:
    path = _export(tmp_path)
    lines = path.read_text().splitlines()
    moves = [i for i, line in enumerate(lines) if line.startswith("U") and ":" in line]
    k = moves[len(moves) // 2]
    value = float(re.match(r"U(-?[\d.]+)", lines[k]).group(1))
    lines[k] = re.sub(r"^U-?[\d.]+", f"U{value + 5.0:.4f}", lines[k])  # 5 mm in 20 ms
    path.write_text("\n".join(lines) + "\n")
    result = check_program(path, ROBOT)
    assert not result.valid
    assert any(f"line {k + 1}:" in e or f"line {k + 2}:" in e for e in result.errors)


def test_bad_export_settings() -> None:
    with pytest.raises(JobError, match=r"export\.program_number = 1002: 1000-1003"):
        ExportSettings(program_number=1002)
    with pytest.raises(
        JobError, match=r"export\.segment_time_ms = 0: must be a whole number in \[1, 4095\]"
    ):
        ExportSettings(segment_time_ms=0)


def _three_passes(rest: bool):
    params = CircleLineCircleParams(passes=3, rest_between_passes=rest)
    path = ToolPath(build_circle_line_circle(params), FlatPlate())
    trajectory = plan_polishing(ROBOT, path).trajectory
    return trajectory, np.where(trajectory.mask("polish"), 10.0, 0.0)


def test_a_long_job_splits_at_its_rests_between_passes(tmp_path: Path) -> None:
    trajectory, force = _three_passes(rest=True)
    program = build_motion_program(ROBOT, trajectory, force, ExportSettings(lines_per_program=6000))
    programs = re.findall(r"OPEN PROG (\d+)", program.text)
    assert len(programs) >= 3  # about 4300 lines per pass: a program per pass at least
    (tmp_path / "program.pmc").write_text(program.text)
    write_trajectory_csv(tmp_path / "trajectory.csv", trajectory)
    result = check_program(tmp_path / "program.pmc", ROBOT)
    assert result.valid, result.errors
    assert result.figures["max_tip_deviation_m"] < 2e-5


def test_without_rests_a_too_long_stretch_says_how_to_split_it() -> None:
    trajectory, force = _three_passes(rest=False)
    with pytest.raises(JobError, match=r"path\.rest_between_passes = true"):
        build_motion_program(ROBOT, trajectory, force, ExportSettings(lines_per_program=6000))
