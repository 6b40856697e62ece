"""Preston removal: a static dwell reproduces the planetary head's influence function."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import fftconvolve

from process.removal import (
    PlanetaryHead,
    compute_removal_map,
    compute_removal_map_shared,
    compute_tif_grid,
    compute_tif_radial,
    convolve_same,
    deposit_bilinear,
)

K_P = 1e-13
HEAD = PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01)
STEP = 1e-3


def _static_dwell(head: PlanetaryHead, force: float, seconds: float):
    uv = np.zeros((1000, 2))
    return compute_removal_map(
        head, K_P, uv, np.full(1000, force), seconds / 1000, half_width_m=0.05, step_m=STEP
    )


def test_static_dwell_matches_the_analytic_influence_function() -> None:
    removal = _static_dwell(HEAD, 10.0, 5.0)
    u, v = np.meshgrid(removal.u_m, removal.v_m, indexing="ij")
    rho = np.hypot(u, v)
    e, r = HEAD.eccentricity_m, HEAD.pad_radius_m
    # Away from the two radii where the TIF has a kink (r - e and r + e) by two grid steps.
    smooth = (np.abs(rho - (r - e)) > 2 * STEP) & (rho < r + e - 2 * STEP)
    pressure = 10.0 / HEAD.area_m2
    expected = np.array([K_P * pressure * 5.0 * compute_tif_radial(HEAD, x) for x in rho[smooth]])
    np.testing.assert_allclose(removal.depth_m[smooth], expected, rtol=0.01)
    assert np.all(removal.depth_m[rho > r + e + STEP] == 0.0)


def test_without_eccentricity_the_tif_is_the_rotating_pad_cone() -> None:
    head = PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.0)
    removal = _static_dwell(head, 10.0, 2.0)
    u, v = np.meshgrid(removal.u_m, removal.v_m, indexing="ij")
    rho = np.hypot(u, v)
    omega = head.revolution_rad_s + head.rotation_rad_s
    cone = K_P * 10.0 / head.area_m2 * omega * rho * 2.0  # k_p p (omega rho) T
    inside = rho < head.pad_radius_m - 2 * STEP
    np.testing.assert_allclose(removal.depth_m[inside], cone[inside], rtol=0.01, atol=1e-15)


def test_removal_is_linear_in_force_and_time() -> None:
    base = _static_dwell(HEAD, 10.0, 1.0).depth_m
    np.testing.assert_allclose(_static_dwell(HEAD, 20.0, 1.0).depth_m, 2 * base, rtol=1e-9)
    np.testing.assert_allclose(_static_dwell(HEAD, 10.0, 3.0).depth_m, 3 * base, rtol=1e-9)


def test_a_moving_tool_removes_in_inverse_proportion_to_its_feed() -> None:
    def line(feed: float) -> float:
        n = round(0.06 / feed / 1e-3)
        uv = np.column_stack([np.linspace(-0.03, 0.03, n), np.zeros(n)])
        removal = compute_removal_map(
            HEAD, K_P, uv, np.full(n, 10.0), 1e-3, half_width_m=0.08, step_m=STEP
        )
        return float(removal.depth_m[removal.u_m.size // 2, removal.v_m.size // 2])

    assert line(0.01) == pytest.approx(2 * line(0.02), rel=0.01)


def test_radial_tif_is_zero_outside_the_swept_area() -> None:
    assert compute_tif_radial(HEAD, 0.0305) == 0.0
    assert compute_tif_radial(HEAD, 0.0) == pytest.approx(
        math.hypot(0.0, HEAD.rotation_rad_s * 0.01)
    )


@pytest.mark.parametrize(("a_shape", "k_shape"), [((64, 64), (21, 21)), ((101, 99), (20, 33))])
def test_fft_convolution_equals_scipys(a_shape, k_shape) -> None:
    rng = np.random.default_rng(4)
    a, kernel = rng.random(a_shape), rng.random(k_shape)
    np.testing.assert_allclose(
        convolve_same(a, kernel), fftconvolve(a, kernel, mode="same"), rtol=0, atol=1e-12
    )


def test_deposit_equals_an_explicit_sum_over_the_samples() -> None:
    rng = np.random.default_rng(3)
    axis = np.arange(-6, 7) * 0.01
    uv = rng.uniform(-0.07, 0.07, (400, 2))  # some outside the grid: dropped
    weight = rng.uniform(-0.5, 2.0, 400)  # some <= 0: dropped
    expected = np.zeros((axis.size, axis.size))
    for (u, v), w in zip(uv, weight, strict=True):
        gx, gy = (u - axis[0]) / 0.01, (v - axis[0]) / 0.01
        if w <= 0 or not (0 <= gx < axis.size - 1 and 0 <= gy < axis.size - 1):
            continue
        i, j = int(gx), int(gy)
        fx, fy = gx - i, gy - j
        expected[i, j] += w * (1 - fx) * (1 - fy)
        expected[i + 1, j] += w * fx * (1 - fy)
        expected[i, j + 1] += w * (1 - fx) * fy
        expected[i + 1, j + 1] += w * fx * fy
    np.testing.assert_allclose(deposit_bilinear(uv, weight, axis), expected, rtol=1e-12, atol=1e-15)


def test_the_shared_map_is_the_map_and_never_stale() -> None:
    rng = np.random.default_rng(4)
    uv = rng.uniform(-0.02, 0.02, (500, 2))
    force = rng.uniform(5.0, 15.0, 500)
    args = {"half_width_m": 0.06, "step_m": STEP}
    first = compute_removal_map_shared(HEAD, K_P, uv, force, 1e-3, **args)
    np.testing.assert_array_equal(
        first.depth_m, compute_removal_map(HEAD, K_P, uv, force, 1e-3, **args).depth_m
    )
    assert compute_removal_map_shared(HEAD, K_P, uv.copy(), force.copy(), 1e-3, **args) is first
    assert not first.depth_m.flags.writeable  # shared: nobody may change it
    changed = force.copy()
    changed[250] += 1.0  # one sample's force differs: a new map
    other = compute_removal_map_shared(HEAD, K_P, uv, changed, 1e-3, **args)
    assert other is not first
    np.testing.assert_array_equal(
        other.depth_m, compute_removal_map(HEAD, K_P, uv, changed, 1e-3, **args).depth_m
    )
    moved = uv.copy()
    moved[0, 0] += 1e-6
    assert compute_removal_map_shared(HEAD, K_P, moved, force, 1e-3, **args) is not first
    assert compute_removal_map_shared(HEAD, K_P, uv, force, 2e-3, **args) is not first


def test_the_tif_is_computed_once_per_head_and_step_and_read_only() -> None:
    kernel, axis = compute_tif_grid(HEAD, STEP)
    assert compute_tif_grid(HEAD, STEP)[0] is kernel
    assert not kernel.flags.writeable and not axis.flags.writeable
    other = PlanetaryHead.from_rpm(0.02, 60.0, 310.0, 0.01)
    assert compute_tif_grid(other, STEP)[0] is not kernel
