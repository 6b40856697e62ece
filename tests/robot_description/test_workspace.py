"""The chosen geometry holds the paper's workpieces with margin (every limit <= 90 % used)."""

from __future__ import annotations

import numpy as np
import pytest

from robot_description import HybridRobot

MAX_USAGE = 0.90
ROBOT = HybridRobot()
CURVATURE_RADIUS_M = 1.0
APERTURE_RADIUS_M = 0.20
CLEARANCES_M = (0.0, 0.05, 0.10)


def _disk(radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    r, theta = np.meshgrid(np.linspace(0.0, radius_m, 41), np.linspace(0.0, 2 * np.pi, 145))
    return (r * np.cos(theta)).ravel(), (r * np.sin(theta)).ravel()


def _surface(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Surface points and tool axes (into the surface) over a 400 mm disk."""
    x, y = _disk(APERTURE_RADIUS_M)
    if kind == "plate":
        points = np.stack([x, y, 0 * x], axis=1)
        return points, np.tile([0.0, 0.0, -1.0], (x.size, 1))
    sag = CURVATURE_RADIUS_M - np.sqrt(CURVATURE_RADIUS_M**2 - x**2 - y**2)
    sign = 1.0 if kind == "concave" else -1.0
    points = np.stack([x, y, sign * sag], axis=1)
    centre = np.array([0.0, 0.0, sign * CURVATURE_RADIUS_M])
    axis = sign * (points - centre) / CURVATURE_RADIUS_M  # into the material
    return points, axis / np.linalg.norm(axis, axis=1, keepdims=True)


@pytest.mark.parametrize("kind", ["plate", "concave", "convex"])
def test_workpiece_is_inside_the_workspace_with_margin(kind: str) -> None:
    points, axis = _surface(kind)
    for clearance in CLEARANCES_M:
        tip = points - clearance * axis
        q, actuators = ROBOT.compute_inverse_kinematics(tip, axis)
        usage = ROBOT.compute_limit_usage(q, actuators)
        assert max(usage.values()) <= MAX_USAGE, (kind, clearance, usage)
        assert np.min(ROBOT.compute_singularity_measure(q)) > 0.2


def test_wrist_does_not_wind_around_a_circle() -> None:
    theta = np.linspace(0.0, 2 * np.pi, 721)
    for radius in (0.10, 0.15):
        tip = np.stack([radius * np.cos(theta), radius * np.sin(theta), 0 * theta], axis=1)
        q, _ = ROBOT.compute_inverse_kinematics(tip, np.tile([0.0, 0.0, -1.0], (theta.size, 1)))
        wrist = q[:, 3:5]
        # Back where it started after a lap, and never more than the platform tilt away.
        np.testing.assert_allclose(wrist[-1], wrist[0], atol=1e-12)
        assert np.max(np.abs(wrist)) < np.radians(15.0)
        assert np.max(np.abs(np.diff(wrist, axis=0))) < np.radians(0.2)
