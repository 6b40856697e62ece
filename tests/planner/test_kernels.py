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
