"""Errors raised by the planner."""

from __future__ import annotations

__all__ = [
    "JerkLimitedMotionError",
    "LimitViolationError",
    "PathError",
    "PlannerError",
    "TimeParameterizationError",
    "WorkpieceError",
]


class PlannerError(Exception):
    """Base class of every error of `planner`."""


class PathError(PlannerError, ValueError):
    """A path description is malformed or does not fit the workpiece (names value and range)."""


class WorkpieceError(PlannerError, ValueError):
    """A workpiece description is malformed, or a mesh cannot be loaded or projected onto."""


class TimeParameterizationError(PlannerError):
    """toppra found no feasible time law (wraps its `None`/failure codes)."""


class JerkLimitedMotionError(PlannerError):
    """ruckig could not compute a move (wraps its error results)."""


class LimitViolationError(PlannerError):
    """The delivered trajectory would exceed a limit at some servo sample."""
