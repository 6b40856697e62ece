"""Planned trajectories and exported programs shared by the motion-program tests."""

from __future__ import annotations

import hashlib
import re
from dataclasses import fields
from functools import cache
from pathlib import Path

import numpy as np

from planner import (
    CircleLineCircleParams,
    FlatPlate,
    SphericalMirror,
    ToolPath,
    Trajectory,
    build_circle_line_circle,
    plan_polishing,
)
from process.motion_program import ExportSettings, build_motion_program
from process.tables import write_csv_columns
from process.trajectory_csv import write_trajectory_csv
from robot_description import HybridRobot

ROBOT = HybridRobot()
CONTACT_N = 10.0


@cache
def planned(kind: str = "plate") -> tuple[Trajectory, np.ndarray]:
    """The default path on the plate or the mirror, 10 N while polishing."""
    piece = FlatPlate() if kind == "plate" else SphericalMirror()
    path = ToolPath(build_circle_line_circle(CircleLineCircleParams()), piece)
    trajectory = plan_polishing(ROBOT, path).trajectory
    return trajectory, np.where(trajectory.mask("polish"), CONTACT_N, 0.0)


def window(trajectory: Trajectory, start: int, stop: int) -> Trajectory:
    """Samples [start, stop) of a trajectory, its clock starting at 0."""
    values = {f.name: getattr(trajectory, f.name)[start:stop] for f in fields(Trajectory)}
    values["t_s"] = values["t_s"] - values["t_s"][0]
    return Trajectory(**values)


@cache
def short() -> tuple[Trajectory, np.ndarray]:
    """The approach and touch-down (~5 s, rest to rest), the force on from the first rest."""
    trajectory, _ = planned("plate")
    speed = np.abs(trajectory.actuator_velocity) / ROBOT.geometry.actuator_velocity_limit
    rests = np.flatnonzero(np.max(speed, axis=1) < 1e-6)
    stop = int(rests[rests > 1000][1]) + 1  # through the second rest after the start
    piece = window(trajectory, 0, stop)
    force = np.zeros(stop)
    force[int(rests[rests > 1000][0]) :] = CONTACT_N
    force[-1] = 0.0
    return piece, force


def write_force_table(path: Path, trajectory: Trajectory, force: np.ndarray) -> None:
    """A force.csv with the planned setpoint (the columns check-program reads)."""
    write_csv_columns(path, ("t_s", "f_desired_N"), [trajectory.t_s, force], ["%.4f", "%.4f"])


def export(
    folder: Path,
    trajectory: Trajectory,
    force: np.ndarray,
    *,
    job_name: str = "job",
    robot: HybridRobot = ROBOT,
    **settings,
) -> Path:
    """Export into `folder` with the run's tables beside the program; returns program.pmc."""
    program = build_motion_program(
        robot, trajectory, force, ExportSettings(**settings), job_name=job_name
    )
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "program.pmc").write_text(program.text)
    # The fixtures plan on a plate at the world origin: (u, v) = (x, y).
    write_trajectory_csv(folder / "trajectory.csv", trajectory, trajectory.tip_position_m[:, :2])
    write_force_table(folder / "force.csv", trajectory, force)
    return folder / "program.pmc"


def body_lines(text: str) -> list[tuple[int, str]]:
    """(1-based line number, line) of every line that is not a comment."""
    return [
        (i + 1, line)
        for i, line in enumerate(text.splitlines())
        if not line.startswith((";", "//"))
    ]


def read(path: Path) -> str:
    """The file's text exactly (no newline translation: a "\r" stays a "\r")."""
    return path.read_bytes().decode("utf-8")


def write(path: Path, text: str) -> None:
    path.write_bytes(text.encode("utf-8"))


def reseal(path: Path) -> None:
    """Recompute the header's sha256 after an edit (a tamperer who knows the format)."""
    lines = read(path).split("\n")[:-1]
    k = next(i for i, line in enumerate(lines) if re.search(r"^(;|//) sha256: ", line))
    rest = "\n".join(lines[:k] + lines[k + 1 :]) + "\n"
    digest = hashlib.sha256(rest.encode()).hexdigest()
    lines[k] = re.sub(r"sha256: [0-9a-f]{64}", f"sha256: {digest}", lines[k])
    write(path, "\n".join(lines) + "\n")


def edit(path: Path, pattern: str, replacement: str, *, nth: int = 0, seal: bool = True) -> int:
    """Replace the first match in the nth matching body line; returns its line number."""
    lines = read(path).split("\n")
    hits = [
        i
        for i, line in enumerate(lines)
        if not line.startswith((";", "//")) and re.search(pattern, line)
    ]
    i = hits[nth]
    lines[i] = re.sub(pattern, replacement, lines[i], count=1)
    write(path, "\n".join(lines))
    if seal:
        reseal(path)
    return i + 1
