"""Errors raised by the force control."""

from __future__ import annotations

__all__ = ["ForceControlError", "ScenarioError", "SimulationError"]


class ForceControlError(Exception):
    """Base class of every error of `force_control`."""


class ScenarioError(ForceControlError, ValueError):
    """A scenario or parameter value is malformed (names the key, the value, the range, unit)."""


class SimulationError(ForceControlError):
    """A simulation could not be carried out (e.g. the integrator did not converge)."""
