"""Kinematics of `HybridRobot`: round trips, Jacobians, singularity measure, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robot_description import ForwardKinematicsError, HybridRobot, UnreachableError

POSITION_TOLERANCE_M = 1e-9
ANGLE_TOLERANCE_RAD = 1e-9
FD_STEP = 1e-6
FD_TOLERANCE = 1e-7

ROBOT = HybridRobot()


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _axis_angle_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


@st.composite
def reachable_poses(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """A tool pose over the work table: tip within 0.25 m of the axis, axis within 35 deg."""
    radius = draw(st.floats(0.0, 0.25))
    azimuth = draw(st.floats(-math.pi, math.pi))
    height = draw(st.floats(-0.05, 0.15))
    tilt = draw(st.floats(0.0, math.radians(35.0)))
    heading = draw(st.floats(-math.pi, math.pi))
    tip = np.array([radius * math.cos(azimuth), radius * math.sin(azimuth), height])
    axis = np.array(
        [math.sin(tilt) * math.cos(heading), math.sin(tilt) * math.sin(heading), -math.cos(tilt)]
    )
    solution = ROBOT.compute_inverse_kinematics(tip, axis, check_limits=False)
    assume(not ROBOT.find_limit_violations(solution.q, solution.actuators))
    return tip, axis


def _paper_path(samples: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Circle r = 150 mm, radial line, circle r = 100 mm on the plate, tool vertical."""
    t = np.linspace(0.0, 2 * np.pi, samples)
    outer = np.stack([0.15 * np.cos(t), 0.15 * np.sin(t), 0 * t], axis=1)
    line = np.stack(
        [np.linspace(0.15, 0.10, samples // 4), 0 * t[: samples // 4], 0 * t[: samples // 4]],
        axis=1,
    )
    inner = np.stack([0.10 * np.cos(t), 0.10 * np.sin(t), 0 * t], axis=1)
    tip = np.concatenate([outer, line, inner])
    return tip, np.tile([0.0, 0.0, -1.0], (tip.shape[0], 1))


@settings(max_examples=1000, suppress_health_check=[HealthCheck.filter_too_much])
@given(reachable_poses())
def test_ik_then_fk_round_trip_on_random_reachable_poses(
    pose: tuple[np.ndarray, np.ndarray],
) -> None:
    tip, axis = pose
    q, actuators = ROBOT.compute_inverse_kinematics(tip, axis)
    by_pinocchio = ROBOT.compute_forward_kinematics(q)
    np.testing.assert_allclose(by_pinocchio.tip_position_m[0], tip, atol=POSITION_TOLERANCE_M)
    assert _axis_angle_error(by_pinocchio.tool_axis[0], axis) < ANGLE_TOLERANCE_RAD
    by_actuators = ROBOT.compute_forward_kinematics_from_actuators(actuators)
    np.testing.assert_allclose(by_actuators.tip_position_m[0], tip, atol=POSITION_TOLERANCE_M)
    assert _axis_angle_error(by_actuators.tool_axis[0], axis) < ANGLE_TOLERANCE_RAD


def test_round_trip_along_the_paper_path() -> None:
    tip, axis = _paper_path()
    q, actuators = ROBOT.compute_inverse_kinematics(tip, axis)
    pose = ROBOT.compute_forward_kinematics(q)
    np.testing.assert_allclose(pose.tip_position_m, tip, atol=POSITION_TOLERANCE_M)
    assert np.max(_axis_angle_error(pose.tool_axis, axis)) < ANGLE_TOLERANCE_RAD
    from_actuators = ROBOT.compute_forward_kinematics_from_actuators(actuators)
    np.testing.assert_allclose(from_actuators.tip_position_m, tip, atol=POSITION_TOLERANCE_M)
    assert np.max(_axis_angle_error(from_actuators.tool_axis, axis)) < ANGLE_TOLERANCE_RAD
    # Branch continuity: no joint jumps between neighbouring samples (spacing < 0.5 mm).
    assert np.max(np.abs(np.diff(q, axis=0))) < 5e-3


def test_closed_form_fk_matches_pinocchio() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(ROBOT.joint_lower, ROBOT.joint_upper, size=(300, 5))
    closed = ROBOT.compute_tool_pose(q)
    pinocchio = ROBOT.compute_forward_kinematics(q)
    np.testing.assert_allclose(closed.tip_position_m, pinocchio.tip_position_m, atol=1e-12)
    np.testing.assert_allclose(closed.rotation, pinocchio.rotation, atol=1e-12)
    # The verification's short cut (no rotation) gives the same tip and axis.
    tip, axis = ROBOT.compute_tip_and_axis_from_actuators(ROBOT.compute_actuators(q), q)
    np.testing.assert_allclose(tip, pinocchio.tip_position_m, atol=1e-12)
    np.testing.assert_allclose(axis, pinocchio.tool_axis, atol=1e-12)
    tip, axis = ROBOT.compute_tip_and_axis_from_actuators(ROBOT.compute_actuators(q))
    np.testing.assert_allclose(tip, pinocchio.tip_position_m, atol=1e-9)
    np.testing.assert_allclose(axis, pinocchio.tool_axis, atol=1e-9)


def _random_q(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.8 * ROBOT.joint_lower, 0.8 * ROBOT.joint_upper, size=(n, 5)) + np.array(
        [0, 0, 0.2 * ROBOT.joint_lower[2], 0, 0]
    )


def test_tool_jacobian_agrees_with_finite_differences() -> None:
    for q in _random_q(20, 11):
        jac = ROBOT.compute_tool_jacobian(q)[0]
        pose = ROBOT.compute_tool_pose(q)
        rotation = pose.rotation[0]
        numeric = np.empty((5, 5))
        for j in range(5):
            dq = np.zeros(5)
            dq[j] = FD_STEP
            plus, minus = ROBOT.compute_tool_pose(q + dq), ROBOT.compute_tool_pose(q - dq)
            numeric[:3, j] = (plus.tip_position_m[0] - minus.tip_position_m[0]) / (2 * FD_STEP)
            # d(axis)/dt = omega x axis; in the tool frame (omega_y, -omega_x, 0).
            daxis = rotation.T @ (plus.tool_axis[0] - minus.tool_axis[0]) / (2 * FD_STEP)
            numeric[3, j], numeric[4, j] = -daxis[1], daxis[0]
        np.testing.assert_allclose(jac, numeric, atol=FD_TOLERANCE)


def test_actuator_jacobian_agrees_with_finite_differences() -> None:
    q = _random_q(50, 5)
    jac = ROBOT.compute_actuator_jacobian(q)
    for j in range(5):
        dq = np.zeros(5)
        dq[j] = FD_STEP
        numeric = (ROBOT.compute_actuators(q + dq) - ROBOT.compute_actuators(q - dq)) / (
            2 * FD_STEP
        )
        np.testing.assert_allclose(jac[:, :, j], numeric, atol=FD_TOLERANCE)


def test_singularity_measure_vanishes_where_the_wrist_axes_align() -> None:
    q = np.array([0.0, 0.0, 0.8, 0.0, 0.0])
    home = ROBOT.compute_singularity_measure(q)[0]
    assert 0.2 < home <= 1.0
    near = q.copy()
    near[4] = math.radians(89.9)
    assert ROBOT.compute_singularity_measure(near)[0] < math.cos(math.radians(89.8))


def test_singularity_measure_of_the_parallel_part_drops_as_it_flattens() -> None:
    # A very long extension makes the legs nearly parallel to the central leg: the platform
    # loses stiffness against tilts, so the measure must fall.
    measures = ROBOT.compute_singularity_measure(
        np.array([[0.0, 0.0, p, 0.0, 0.0] for p in (0.6, 1.0, 3.0, 10.0)])
    )
    assert np.all(np.diff(measures) < 0)
    assert measures[-1] < 0.05


def test_singularity_measure_matches_an_svd_of_numerical_jacobians() -> None:
    # Reference: d l / d q (checked above against differences) times the inverse of the
    # wrist centre's d c / d q by central differences, its singular values by LAPACK.
    rng = np.random.default_rng(7)
    q = np.column_stack(
        [
            rng.uniform(-0.2, 0.2, 20),
            rng.uniform(-0.2, 0.2, 20),
            rng.uniform(0.6, 1.0, 20),
            rng.uniform(-0.5, 0.5, 20),
            rng.uniform(-1.2, 1.2, 20),
        ]
    )
    g = ROBOT.geometry

    def centre(x: np.ndarray) -> np.ndarray:
        pose = ROBOT.compute_tool_pose(x)
        return pose.tip_position_m - g.tool_length_m * pose.tool_axis

    dl_dq = ROBOT.compute_actuator_jacobian(q)[:, :3, :3]
    dc_dq = np.empty((q.shape[0], 3, 3))
    for j in range(3):
        dq = np.zeros(5)
        dq[j] = FD_STEP
        dc_dq[:, :, j] = (centre(q + dq) - centre(q - dq)) / (2 * FD_STEP)
    sv = np.linalg.svd(dl_dq @ np.linalg.inv(dc_dq), compute_uv=False)
    expected = np.minimum(sv[:, -1] / sv[:, 0], np.abs(np.cos(q[:, 4])))
    np.testing.assert_allclose(ROBOT.compute_singularity_measure(q), expected, atol=1e-7)


# ---- bad input -------------------------------------------------------------------------
DOWN = np.array([0.0, 0.0, -1.0])


@pytest.mark.parametrize(
    ("tip", "axis", "pattern"),
    [
        ([0.0, np.nan, 0.0], DOWN, r"tip_position_m\[0\] = \[0\.0, nan, 0\.0\] is not finite"),
        ([0.0, 0.0, 0.0], [0.0, np.inf, -1.0], r"tool_axis\[0\] = \[0\.0, inf, -1\.0\]"),
        (
            [0.0, 0.0, 0.0],
            [0.0, 0.0, -1.1],
            r"tool_axis\[0\] = \[0\.0, 0\.0, -1\.1\] has norm 1\.1",
        ),
        ([[0.0, 0.0]], DOWN, r"shape \(N, 3\).*\(1, 2\)"),
        (np.zeros((2, 3)), np.tile(DOWN, (3, 1)), r"2 poses but tool_axis has 3"),
    ],
)
def test_malformed_poses_raise_value_error_naming_the_value(tip, axis, pattern) -> None:
    with pytest.raises(ValueError, match=pattern):
        ROBOT.compute_inverse_kinematics(tip, axis)


def test_unreachable_pose_names_pose_limit_and_excess() -> None:
    tips = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.9, 0.0, 0.0]])
    with pytest.raises(
        UnreachableError,
        match=r"pose 2 .*tip \[0\.9, 0\.0, 0\.0\].*central leg tilt .* exceeds its range .* by",
    ) as info:
        ROBOT.compute_inverse_kinematics(tips, np.tile(DOWN, (3, 1)))
    assert info.value.index == 2
    assert info.value.limit == "leg 2 length"  # the worst of the failing limits
    assert info.value.excess > 0


def test_pose_too_low_breaks_the_leg_stroke() -> None:
    with pytest.raises(
        UnreachableError, match=r"leg \d length .* exceeds its range \[0\.6, 1\.1\] m"
    ):
        ROBOT.compute_inverse_kinematics([0.0, 0.0, -0.3], DOWN)


def test_unreachable_check_can_be_skipped() -> None:
    q, _ = ROBOT.compute_inverse_kinematics([0.0, 0.0, -0.3], DOWN, check_limits=False)
    assert q[0, 2] > ROBOT.geometry.extension_range_m[1]


def test_fk_from_impossible_leg_lengths_raises() -> None:
    with pytest.raises(ForwardKinematicsError, match=r"pose 0 \(legs \[0\.05, 0\.05, 0\.05\] m\)"):
        ROBOT.compute_joints_from_actuators([0.05, 0.05, 0.05, 0.0, 0.0])


def test_limit_extremes_in_one_pass_equal_those_of_every_value() -> None:
    from robot_description import _kinematics as kin

    rng = np.random.default_rng(2)
    q = rng.uniform(ROBOT.joint_lower, ROBOT.joint_upper, size=(2000, 5))
    actuators = ROBOT.compute_actuators(q)
    low, high = kin.compute_limit_extremes(q, actuators)
    values = kin.compute_limit_values(q, actuators)  # tilt, extension, legs, wrist per pose
    np.testing.assert_array_equal(low, values.min(axis=0))
    np.testing.assert_array_equal(high, values.max(axis=0))
    q[7, 1] = np.nan  # a NaN must show as out of range, not vanish from the extremes
    actuators[9, 2] = np.nan
    low, high = kin.compute_limit_extremes(q, actuators)
    assert low[0] == -np.inf and high[0] == np.inf
    assert low[4] == -np.inf and high[4] == np.inf
