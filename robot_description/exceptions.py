"""Errors raised by the robot description."""

from __future__ import annotations

__all__ = [
    "ForwardKinematicsError",
    "GeometryError",
    "RobotDescriptionError",
    "UnreachableError",
]


class RobotDescriptionError(Exception):
    """Base class of every error of `robot_description`."""


class GeometryError(RobotDescriptionError, ValueError):
    """A geometry file or geometry value is malformed (names the file, key, value, expectation)."""


class UnreachableError(RobotDescriptionError, ValueError):
    """A tool pose is outside the workspace: names the pose, the failing limit and by how much."""

    def __init__(self, message: str, *, index: int, limit: str, excess: float) -> None:
        super().__init__(message)
        self.index = index
        self.limit = limit
        self.excess = excess


class ForwardKinematicsError(RobotDescriptionError):
    """The Newton iteration of the forward kinematics from the actuators did not converge."""
