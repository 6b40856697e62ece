"""`ActuatorPath`: exact positions, table derivatives as good as differences at every sample."""

from __future__ import annotations

import numpy as np
import pytest

from planner import CircleLineCircleParams, FlatPlate, SphericalMirror, ToolPath
from planner import build_circle_line_circle as build
from planner.actuator_path import DERIVATIVE_STEP_M, ActuatorPath
from robot_description import HybridRobot

ROBOT = HybridRobot()
G = ROBOT.geometry
FEED = 0.040  # the fastest feed the planner tests use [m/s]

WORKPIECES = {
    "plate": FlatPlate(),
    "concave": SphericalMirror(concave=True),
    "convex": SphericalMirror(concave=False),
}


@pytest.mark.parametrize("name", list(WORKPIECES))
def test_table_derivatives_match_differences_at_every_sample(name: str) -> None:
    path = ToolPath(build(CircleLineCircleParams()), WORKPIECES[name])
    actuator_path = ActuatorPath(ROBOT, path)
    s = np.linspace(0.0, path.length, 300_001)  # every 5 um
    h = DERIVATIVE_STEP_M
    centre, plus, minus = (actuator_path.actuators(s + d) for d in (0.0, h, -h))
    d1, d2 = actuator_path.derivatives(s)
    # What the table changes in speeds and accelerations at 40 mm/s, as fractions of the
    # limits: far below the planner's 1 % tolerance (d2 differs most within 0.1 mm of a join,
    # where the reference differences themselves smear the blend's jump in d3a/ds3).
    velocity_error = np.max(np.abs(d1 - (plus - minus) / (2 * h)), axis=0) * FEED
    acceleration_error = np.max(np.abs(d2 - (plus - 2 * centre + minus) / h**2), axis=0) * FEED**2
    assert np.all(velocity_error <= 1e-4 * G.actuator_velocity_limit)
    assert np.all(acceleration_error <= 2.5e-3 * G.actuator_acceleration_limit)


def test_positions_are_the_closed_form_ik_at_any_s() -> None:
    path = ToolPath(build(CircleLineCircleParams()), SphericalMirror(concave=True))
    actuator_path = ActuatorPath(ROBOT, path)
    s = np.random.default_rng(3).uniform(0.0, path.length, 1000)
    poses = path.evaluate(s)
    ik = ROBOT.compute_inverse_kinematics(poses.tip_position_m, poses.tool_axis)
    np.testing.assert_array_equal(actuator_path.actuators(s), ik.actuators)
    sampled = actuator_path.sample_motion(np.sort(s), np.ones(s.size), np.zeros(s.size))
    d1, _ = actuator_path.derivatives(np.sort(s))
    np.testing.assert_allclose(sampled.velocity, d1, rtol=0, atol=1e-15)


def test_unsorted_arc_lengths_give_the_same_derivatives() -> None:
    path = ToolPath(build(CircleLineCircleParams()), FlatPlate())
    actuator_path = ActuatorPath(ROBOT, path)
    s = np.random.default_rng(5).uniform(0.0, path.length, 2000)
    order = np.argsort(s)
    for unsorted, ordered in zip(
        actuator_path.derivatives(s), actuator_path.derivatives(s[order]), strict=True
    ):
        np.testing.assert_array_equal(unsorted[order], ordered)
