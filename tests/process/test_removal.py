"""Preston removal: a static dwell reproduces the planetary head's influence function."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import fftconvolve

from process.removal import PlanetaryHead, compute_removal_map, compute_tif_radial, convolve_same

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
