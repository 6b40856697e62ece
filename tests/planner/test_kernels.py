"""The planner's one-pass kernels: extremes and errors that a NaN or a flip cannot hide."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner._kernels import compute_column_peaks, compute_pose_errors, compute_rates


def test_column_peaks_find_the_largest_magnitude_and_keep_a_nan() -> None:
    values = np.array([[1.0, -2.0], [-3.0, 1.0], [2.0, np.nan], [0.5, 5.0]])
    peak, row = compute_column_peaks(values)
    assert peak[0] == 3.0 and row[0] == 1
    assert math.isnan(peak[1]) and row[1] == 2  # a later 5.0 must not replace the NaN


def test_pose_errors_measure_small_and_large_angles() -> None:
    rng = np.random.default_rng(11)
    n = 500
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    planned = rng.normal(size=(n, 3))
    planned /= np.linalg.norm(planned, axis=1, keepdims=True)
    tip = rng.normal(size=(n, 3))
    planned_tip = tip + rng.normal(scale=1e-6, size=(n, 3))
    tip_error, tip_row, axis_error, axis_row = compute_pose_errors(tip, axis, planned_tip, planned)
    distances = np.linalg.norm(tip - planned_tip, axis=1)
    angles = np.arccos(np.clip(np.sum(axis * planned, axis=1), -1.0, 1.0))
    assert tip_error == distances.max() and tip_row == np.argmax(distances)
    assert axis_row == np.argmax(angles)  # beyond 90 deg too (random axes reach ~180 deg)
    assert axis_error == pytest.approx(angles.max(), abs=1e-7)  # arccos is coarse near pi
    # A tiny angle, which arccos of the dot product would round to 0.
    a = np.array([[0.0, 0.0, 1.0]])
    b = np.array([[math.sin(1e-9), 0.0, math.cos(1e-9)]])
    assert compute_pose_errors(tip[:1], a, tip[:1], b)[2] == pytest.approx(1e-9, rel=1e-6)


def test_pose_errors_keep_a_nan_as_the_worst() -> None:
    tip = np.zeros((3, 3))
    planned_tip = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 0.0, 0.0]])
    axis = np.tile([0.0, 0.0, 1.0], (3, 1))
    planned_axis = np.array([[0.0, 0.0, 1.0], [0.0, np.nan, 1.0], [0.0, 1.0, 0.0]])
    tip_error, tip_row, axis_error, axis_row = compute_pose_errors(
        tip, axis, planned_tip, planned_axis
    )
    assert math.isnan(tip_error) and tip_row == 1
    assert math.isnan(axis_error) and axis_row == 1


def test_rates_follow_the_chain_rule_on_a_quadratic() -> None:
    # a(s) = s^2 per column: a' = 2 s, a'' = 2 exactly; the Hermite of a' is exact for it.
    nodes = np.linspace(0.0, 1.0, 11)
    d1 = np.column_stack([2 * nodes] * 5)
    d2 = np.full((11, 5), 2.0)
    s = np.linspace(0.0, 1.0, 101)
    sd, sdd = np.full(101, 0.3), np.full(101, -0.1)
    velocity, acceleration = compute_rates(nodes, d1, d2, s, sd, sdd)
    np.testing.assert_allclose(velocity, (2 * s * 0.3)[:, None] * np.ones(5), atol=1e-15)
    np.testing.assert_allclose(
        acceleration, (2 * 0.09 + 2 * s * -0.1)[:, None] * np.ones(5), atol=1e-15
    )


def test_time_law_samples_follow_constant_acceleration_between_grid_points() -> None:
    from planner.time_parameterization import time_law_from_speeds

    s = np.array([0.0, 0.001, 0.002, 0.01, 0.5, 0.51])
    sd = np.array([0.0, 0.01, 0.02, 0.02, 0.02, 0.0])
    law = time_law_from_speeds(s, sd)
    t = np.linspace(-1.0, law.duration_s + 1.0, 10001)  # beyond both ends: clipped
    position, speed, acceleration = law.sample(t)
    tc = np.clip(t, 0.0, law.duration_s)
    i = np.clip(np.searchsorted(law.t_grid, tc, side="right") - 1, 0, s.size - 2)
    accel = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * np.diff(s))
    tau = tc - law.t_grid[i]
    np.testing.assert_allclose(position, s[i] + sd[i] * tau + 0.5 * accel[i] * tau**2, atol=1e-15)
    np.testing.assert_allclose(speed, np.maximum(sd[i] + accel[i] * tau, 0.0), atol=1e-15)
    np.testing.assert_array_equal(acceleration, accel[i])
    assert position[0] == 0.0 and position[-1] == s[-1] and abs(speed[-1]) < 1e-15
    # Any order of t gives the same samples.
    backwards = law.sample(t[::-1].copy())
    for forward, reverse in zip((position, speed, acceleration), backwards, strict=True):
        np.testing.assert_array_equal(forward, reverse[::-1])
