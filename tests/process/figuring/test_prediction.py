"""Removal predicted from servo samples; dwell -> feed -> samples -> the predicted residual."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from process.figuring.dwell_solver import compute_dwell_bounds, solve_dwell
from process.figuring.feed_profile import compute_feed_profile
from process.figuring.prediction import predict_from_dwell, predict_from_samples
from process.figuring.surface_map import PlacedSurface
from process.figuring.tif import compute_preston_tif
from process.removal import PlanetaryHead, compute_tif_radial

HEAD = PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01)
K_P = 1e-13


def _surface(function, radius: float, step: float, tif_radius: float) -> PlacedSurface:
    return PlacedSurface.on_disc(
        function, radius_m=radius, half_width_m=radius + tif_radius + 2 * step, step_m=step
    )


@pytest.mark.parametrize("seed", range(5))
def test_removal_is_the_explicit_sum_over_servo_samples(seed: int) -> None:
    rng = np.random.default_rng(seed)
    step = 1e-3
    tif = compute_preston_tif(HEAD, K_P, step)
    surface = _surface(lambda u, v: 0 * u, 0.01, step, tif.radius_m)
    n, dt = 300, 1e-3
    uv = rng.uniform(-0.01, 0.01, (n, 2))
    force = rng.uniform(5.0, 15.0, n)
    prediction = predict_from_samples(surface, tif, uv, force, dt)
    # Explicit: sum_k F_k dt TIF(x - p_k), with the TIF interpolated bilinearly between its
    # nodes (what a bilinear deposit convolved on the grid is, exactly).
    interpolate = RegularGridInterpolator(
        (tif.axis_m, tif.axis_m), tif.rate_m_per_s_per_N, bounds_error=False, fill_value=0.0
    )
    u, v = np.meshgrid(surface.u_m, surface.v_m, indexing="ij")
    picks = rng.choice(u.size, 40, replace=False)
    nodes = np.stack([u.ravel()[picks], v.ravel()[picks]], axis=1)
    explicit = np.array([np.sum(force * dt * interpolate(x - uv)) for x in nodes])
    got = prediction.removal_m.ravel()[picks]
    np.testing.assert_allclose(got, explicit, rtol=1e-9, atol=1e-9 * explicit.max())
    # And with the model's exact TIF at the exact offsets: within the bilinear error, ~1 % of
    # the peak near the TIF's two kinks (rho = r_p -+ e).
    scale = K_P / HEAD.area_m2
    exact = np.array(
        [
            np.sum(force * dt * scale * np.array([compute_tif_radial(HEAD, r) for r in rho]))
            for rho in (np.hypot(*(x - uv).T) for x in nodes[:8])
        ]
    )
    np.testing.assert_allclose(got[:8], exact, rtol=0.01, atol=0.01 * np.max(explicit))


def _raster(half_m: float, pitch_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Boustrophedon lines along u, pitch apart in v, 0.5 mm points: (s, uv)."""
    lines = np.arange(-half_m, half_m + 1e-12, pitch_m)
    u = np.arange(-half_m, half_m + 1e-12, 5e-4)
    points = [
        np.stack([u if i % 2 == 0 else u[::-1], np.full(u.size, y)], 1) for i, y in enumerate(lines)
    ]
    uv = np.concatenate(points)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))])
    return s, uv


@pytest.mark.parametrize("seed", range(5))
def test_a_zernike_and_ripple_map_is_reduced_by_the_predicted_factor(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # Pitch = grid step: a coarser raster prints through (a 4 mm pitch on this 2 mm grid adds
    # 0.8 % of the initial RMS, which the ideal dwell map does not contain).
    step, radius, pitch = 2e-3, 0.06, 0.002
    feed_min, feed_max = 1e-4, 0.05
    tif = compute_preston_tif(HEAD, K_P, step)
    a = rng.normal(0.0, 60e-9, 3)  # ~20 nm RMS
    period, angle = rng.uniform(0.07, 0.1), rng.uniform(0.0, np.pi)

    def error(u, v):
        x, y = u / radius, v / radius
        r2 = x * x + y * y
        ripple = np.cos(2 * np.pi * (u * np.cos(angle) + v * np.sin(angle)) / period)
        return a[0] * (x * x - y * y) + a[1] * (3 * r2 - 2) * y + a[2] * r2 + 3e-9 * ripple

    surface = _surface(error, radius, step, tif.radius_m)
    tau_min, tau_max = compute_dwell_bounds(pitch, feed_min, feed_max)
    solution = solve_dwell(
        surface, tif, force_N=10.0, min_dwell_s_per_m2=tau_min, max_dwell_s_per_m2=tau_max
    )
    ideal = predict_from_dwell(surface, solution)
    assert ideal.residual_rms_m == pytest.approx(solution.residual_rms_m, rel=1e-12)
    s, uv = _raster(surface.u_m[-2], pitch)
    profile = compute_feed_profile(
        surface.u_m,
        surface.v_m,
        solution.dwell_s_per_m2,
        s,
        uv,
        pitch_m=pitch,
        feed_min_m_s=feed_min,
        feed_max_m_s=feed_max,
    )
    # The samples: t(s) = integral ds / v(s), sampled every dt.
    t_of_s = np.concatenate(
        [
            [0.0],
            np.cumsum(np.diff(s) * 0.5 * (1 / profile.feed_m_s[1:] + 1 / profile.feed_m_s[:-1])),
        ]
    )
    dt = 0.02
    t = np.arange(0.0, t_of_s[-1], dt)
    s_k = np.interp(t, t_of_s, s)
    uv_k = np.stack([np.interp(s_k, s, uv[:, 0]), np.interp(s_k, s, uv[:, 1])], axis=1)
    force = 10.0 + rng.normal(0.0, 0.1, t.size)  # a force loop's noise
    delivered = predict_from_samples(surface, tif, uv_k, force, dt)
    predicted_factor = solution.initial_rms_m / solution.residual_rms_m
    factor = delivered.initial_rms_m / delivered.residual_rms_m
    assert predicted_factor >= 8.0
    assert factor == pytest.approx(predicted_factor, rel=0.1)
    assert t_of_s[-1] == pytest.approx(solution.process_time_s, rel=0.05)
