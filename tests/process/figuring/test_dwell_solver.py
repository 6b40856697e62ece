"""The dwell solver: its FFT operator, a known dwell recovered, bounds, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear
from scipy.signal import fftconvolve

from process.figuring.dwell_solver import (
    FftConvolution,
    build_dwell_problem,
    compute_cutoff_rad_m,
    compute_dwell_bounds,
    solve_dwell,
)
from process.figuring.exceptions import DwellError
from process.figuring.surface_map import PlacedSurface
from process.figuring.tif import compute_preston_tif
from process.removal import PlanetaryHead

H = 2e-3
RADIUS = 0.04
FORCE = 10.0
TIF = compute_preston_tif(PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01), 1e-13, H)


def _surface(error_function, radius: float = RADIUS, margin: float = 2 * H) -> PlacedSurface:
    return PlacedSurface.on_disc(
        error_function, radius_m=radius, half_width_m=radius + TIF.radius_m + margin, step_m=H
    )


def test_the_operator_is_a_same_convolution_and_its_adjoint() -> None:
    rng = np.random.default_rng(3)
    kernel = rng.random((7, 7))
    x, y = rng.random((20, 20)), rng.random((20, 20))
    operator = FftConvolution(kernel, 20)
    np.testing.assert_allclose(operator.forward(x), fftconvolve(x, kernel, "same"), atol=1e-12)
    assert np.sum(operator.forward(x) * y) == pytest.approx(np.sum(x * operator.adjoint(y)))


def test_the_circular_operator_equals_the_padded_one_where_the_solver_uses_it() -> None:
    surface = _surface(lambda u, v: u)
    u, v = np.meshgrid(surface.u_m, surface.v_m, indexing="ij")
    region = np.hypot(u, v) <= RADIUS + TIF.radius_m + 1e-9
    rng = np.random.default_rng(4)
    x = np.where(region, rng.random(u.shape), 0.0)
    y = np.where(surface.aperture, rng.random(u.shape), 0.0)
    n = u.shape[0]
    padded = FftConvolution(TIF.rate_m_per_s_per_N, n)
    circular = FftConvolution(TIF.rate_m_per_s_per_N, n, circular=True)
    a = surface.aperture
    np.testing.assert_allclose(circular.forward(x)[a], padded.forward(x)[a], rtol=1e-10)
    np.testing.assert_allclose(
        circular.adjoint(y)[region],
        padded.adjoint(y)[region],
        rtol=1e-9,
        atol=1e-9 * padded.adjoint(y).max(),
    )
    # Beyond the region the torus wraps: the two differ there (the test can fail).
    ones = np.ones(u.shape)
    assert not np.allclose(circular.forward(ones), padded.forward(ones), rtol=1e-6, atol=0)


@pytest.mark.parametrize("seed", range(5))
def test_a_known_dwell_is_recovered_up_to_a_uniform_dwell(seed: int) -> None:
    """A dwell the TIF resolves (periods >= 80 mm, where it passes >= ~50 %)."""
    rng = np.random.default_rng(seed)
    tau_min = 2000.0
    radius = 0.08
    reach = radius + TIF.radius_m
    a, b, period = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.08, 0.15)

    def truth_at(u, v):
        bump = np.cos(2 * np.pi * v / period) * np.exp(-(u**2 + v**2) / 0.05**2)
        return tau_min + 3e4 * (1 + a * u / reach + b * v / reach + 0.4 * bump)

    probe = _surface(lambda u, v: u, radius)
    u, v = np.meshgrid(probe.u_m, probe.v_m, indexing="ij")
    region = np.hypot(u, v) <= reach + 1e-9
    truth = np.where(region, truth_at(u, v), 0.0)
    removal = FORCE * H * H * FftConvolution(TIF.rate_m_per_s_per_N, u.shape[0]).forward(truth)
    surface = _surface(lambda uu, vv: removal, radius)
    exact = solve_dwell(
        surface,
        TIF,
        force_N=FORCE,
        min_dwell_s_per_m2=tau_min,
        max_iterations=500,
        cutoff_fraction=0.0,
    )
    # Without smoothing the fit converges to the exact removal (the dwell is then any of
    # many: the TIF does not see its highest frequencies).
    assert exact.residual_rms_m < 0.01 * exact.initial_rms_m
    solution = solve_dwell(
        surface, TIF, force_N=FORCE, min_dwell_s_per_m2=tau_min, max_iterations=2000
    )
    assert solution.converged
    # The smoothing biases the fit by ~(alpha / T(k))^2 (k / k_c)^2 at each frequency k
    # (T: the TIF's transfer): < 0.3 % at periods >= 80 mm.
    assert solution.residual_rms_m < 0.01 * solution.initial_rms_m
    # The free piston makes the dwell unique only up to a uniform dwell, and only where the
    # whole TIF lies in the aperture (nearer the edge part of its removal is not measured).
    inside = np.hypot(u, v) <= radius - TIF.radius_m
    difference = (solution.dwell_s_per_m2 - truth)[inside]
    assert np.std(difference) < 0.1 * np.std(truth[inside])


def test_bounds_the_extra_removal_and_the_region() -> None:
    surface = _surface(lambda u, v: 2e-8 * (u**2 - v**2) / RADIUS**2 + 5e-9 * u / RADIUS)
    tau_min, tau_max = compute_dwell_bounds(0.005, 0.002, 0.05)
    solution = solve_dwell(
        surface, TIF, force_N=FORCE, min_dwell_s_per_m2=tau_min, max_dwell_s_per_m2=tau_max
    )
    d = solution.dwell_s_per_m2
    assert np.all(d[solution.region] >= tau_min) and np.all(d[solution.region] <= tau_max)
    assert np.all(d[~solution.region] == 0.0)
    # tau_min alone removes F tau_min V wherever the whole TIF lies in the region.
    floor = FORCE * tau_min * TIF.volume_rate_m3_per_s_per_N
    z = surface.error_m[surface.aperture]
    assert solution.extra_removal_m >= floor - np.mean(z - z.min()) - 1e-12
    assert solution.residual_rms_m < 0.1 * solution.initial_rms_m
    assert solution.process_time_s == pytest.approx(np.sum(d) * H * H)


def test_the_cutoff_is_where_the_tif_stops_passing() -> None:
    k = compute_cutoff_rad_m(TIF, 0.05)
    n = 1024
    spectrum = np.abs(np.fft.fft2(TIF.rate_m_per_s_per_N, (n, n)))
    spectrum /= spectrum[0, 0]
    f = 2 * np.pi * np.fft.fftfreq(n, H)
    radius = np.hypot(*np.meshgrid(f, f, indexing="ij"))
    assert np.all(spectrum[radius > k * 1.02] < 0.05)
    assert np.any(spectrum[(radius > k * 0.98) & (radius <= k * 1.02)] >= 0.045)


H_COARSE = 4e-3
TIF_COARSE = compute_preston_tif(PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01), 1e-13, H_COARSE)
OBJECTIVE_RTOL = 1e-4
"""The solver's objective against lsq_linear's optimum (measured: <= 1e-6 relative)."""
BOUND_BINDING_RTOL = 2e-3
"""The same where both bounds bind (projected FISTA; measured: <= 6.5e-4 relative)."""


def _coarse_surface(seed: int) -> PlacedSurface:
    """A 40 mm aperture at 4 mm (950 dwell nodes: lsq_linear takes ~1 s)."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=3) * 2e-8
    return PlacedSurface.on_disc(
        lambda u, v: (a[0] * (u * u - v * v) + a[1] * u * v) / RADIUS**2 + a[2] * np.cos(u / 0.012),
        radius_m=RADIUS,
        half_width_m=RADIUS + TIF_COARSE.radius_m + 2 * H_COARSE,
        step_m=H_COARSE,
    )


def _objective(surface: PlacedSurface, dwell: np.ndarray) -> float:
    setup = build_dwell_problem(surface, TIF_COARSE, force_N=FORCE)
    x = np.zeros(setup.problem.shape, np.float32)
    x[: dwell.shape[0], : dwell.shape[1]] = dwell / setup.tau_scale
    return setup.problem.value_gradient(x)[0]


def test_the_explicit_system_is_the_objective() -> None:
    surface = _coarse_surface(0)
    setup = build_dwell_problem(surface, TIF_COARSE, force_N=FORCE)
    problem = setup.problem
    matrix, target = problem.build_explicit_system()
    rng = np.random.default_rng(1)
    x = np.where(problem.region, rng.uniform(0.5, 2.0, problem.shape), 0.0).astype(np.float32)
    columns = x[problem.region].astype(float)
    data = matrix[: problem.n_a, :-1] @ columns - target[: problem.n_a]
    piston = -np.mean(data) * np.sqrt(problem.n_a)  # the optimal piston, in units of z_s
    explicit = 0.5 * float(np.sum((matrix @ np.append(columns, piston) - target) ** 2))
    assert problem.value_gradient(x)[0] == pytest.approx(explicit, rel=1e-5)
    # The gradient agrees with the matrix's (free columns only).
    gradient = matrix[:, :-1].T @ (matrix @ np.append(columns, piston) - target)
    np.testing.assert_allclose(
        problem.value_gradient(x)[1][problem.region],
        gradient,
        rtol=1e-3,
        atol=1e-6 * abs(gradient).max(),
    )


@pytest.mark.parametrize(("seed", "max_dwell"), [(0, None), (1, None), (1, 4e4)])
def test_the_solver_reaches_lsq_linears_optimum(seed: int, max_dwell: float | None) -> None:
    """Same objective, same bounds: scipy's bounded least squares on the explicit matrix."""
    surface = _coarse_surface(seed)
    tau_min = 4000.0
    solution = solve_dwell(
        surface,
        TIF_COARSE,
        force_N=FORCE,
        min_dwell_s_per_m2=tau_min,
        max_dwell_s_per_m2=max_dwell,
        dwell_time_tolerance=0.0,
    )
    setup = build_dwell_problem(surface, TIF_COARSE, force_N=FORCE)
    matrix, target = setup.problem.build_explicit_system()
    n_x = matrix.shape[1] - 1
    upper = np.inf if max_dwell is None else max_dwell / setup.tau_scale
    result = lsq_linear(
        matrix,
        target,
        bounds=(
            np.append(np.full(n_x, tau_min / setup.tau_scale), -np.inf),
            np.append(np.full(n_x, upper), np.inf),
        ),
        lsq_solver="lsmr",
        lsmr_tol="auto",
        max_iter=500,
    )
    assert result.status > 0
    optimum = 0.5 * float(np.sum((matrix @ result.x - target) ** 2))
    ours = _objective(surface, solution.dwell_s_per_m2)
    assert solution.converged
    if max_dwell is None:
        assert solution.projected_iterations == 0
        assert ours <= optimum * (1 + OBJECTIVE_RTOL)
        # The least uniform dwell at the optimum: the lowest node sits on tau_min.
        assert solution.dwell_s_per_m2[solution.region].min() == pytest.approx(tau_min)
    else:  # the optimum's spread exceeds the bounds: both bind
        assert solution.projected_iterations > 0
        assert np.isclose(solution.dwell_s_per_m2.max(), max_dwell)
        assert ours <= optimum * (1 + BOUND_BINDING_RTOL)


@pytest.mark.parametrize("seed", range(5))
def test_a_restricted_region_gets_all_the_dwell_and_its_optimum(seed: int) -> None:
    """The dwell only where the path reaches (a disc short of the aperture + TIF radius, cut
    by a random half-plane): none outside, and lsq_linear's optimum on the same region."""
    surface = _coarse_surface(seed)
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(surface.u_m, surface.v_m, indexing="ij")
    full = build_dwell_problem(surface, TIF_COARSE, force_N=FORCE).region
    reach = float(np.max(np.hypot(u, v)[full]))
    angle = rng.uniform(0, 2 * np.pi)
    allowed = (np.hypot(u, v) <= rng.uniform(0.75, 0.9) * reach) & (
        u * np.cos(angle) + v * np.sin(angle) <= rng.uniform(0.3, 0.6) * reach
    )
    tau_min = 4000.0
    solution = solve_dwell(
        surface,
        TIF_COARSE,
        force_N=FORCE,
        min_dwell_s_per_m2=tau_min,
        dwell_time_tolerance=0.0,
        region=allowed,
    )
    assert np.array_equal(solution.region, allowed & full)
    assert np.all(solution.dwell_s_per_m2[~allowed] == 0.0)
    assert np.all(solution.dwell_s_per_m2[allowed] >= tau_min)
    setup = build_dwell_problem(surface, TIF_COARSE, force_N=FORCE, region=allowed)
    assert setup.restricted
    matrix, target = setup.problem.build_explicit_system()
    n_x = matrix.shape[1] - 1
    result = lsq_linear(
        matrix,
        target,
        bounds=(np.append(np.full(n_x, tau_min / setup.tau_scale), -np.inf), np.inf),
        lsq_solver="lsmr",
        lsmr_tol="auto",
        max_iter=500,
    )
    assert result.status > 0
    optimum = 0.5 * float(np.sum((matrix @ result.x - target) ** 2))
    x = np.zeros(setup.problem.shape, np.float32)
    x[: u.shape[0], : u.shape[1]] = solution.dwell_s_per_m2 / setup.tau_scale
    ours = setup.problem.value_gradient(x)[0]
    assert ours <= optimum * (1 + BOUND_BINDING_RTOL)
    # The restricted solve still removes most of the error inside the aperture.
    assert solution.residual_rms_m < 0.5 * solution.initial_rms_m


def test_a_region_of_another_shape_or_out_of_reach_is_refused() -> None:
    surface = _coarse_surface(0)
    shape = surface.error_m.shape
    with pytest.raises(DwellError, match="shape"):
        solve_dwell(
            surface,
            TIF_COARSE,
            force_N=FORCE,
            min_dwell_s_per_m2=1.0,
            region=np.ones((shape[0] - 1, shape[1]), bool),
        )
    with pytest.raises(DwellError, match="no node"):
        solve_dwell(
            surface,
            TIF_COARSE,
            force_N=FORCE,
            min_dwell_s_per_m2=1.0,
            region=np.zeros(shape, bool),
        )


def test_the_dwell_time_trim_keeps_the_residual_within_its_tolerance() -> None:
    surface = _coarse_surface(2)
    exact, trimmed = (
        solve_dwell(
            surface,
            TIF_COARSE,
            force_N=FORCE,
            min_dwell_s_per_m2=4000.0,
            dwell_time_tolerance=tolerance,
        )
        for tolerance in (0.0, 0.05)
    )
    assert exact.residual_rms_m == pytest.approx(exact.optimum_residual_rms_m, rel=1e-4)
    assert trimmed.optimum_residual_rms_m == pytest.approx(exact.residual_rms_m, rel=1e-4)
    assert trimmed.residual_rms_m <= 1.05 * exact.residual_rms_m * (1 + 1e-4)
    assert trimmed.process_time_s < exact.process_time_s  # it saves dwell (the test can fail)
    assert np.all(trimmed.dwell_s_per_m2[trimmed.region] >= 4000.0)


def test_bad_dwell_problems() -> None:
    surface = _surface(lambda u, v: 1e-8 * u)
    with pytest.raises(DwellError, match=r"planner\.feed_min_m_s = 0\.1 m/s exceeds"):
        compute_dwell_bounds(0.005, 0.1, 0.05)
    with pytest.raises(DwellError, match=r"path\.pitch_m = 0: must be > 0"):
        compute_dwell_bounds(0, 0.001, 0.05)
    with pytest.raises(DwellError, match=r"TIF spacing 0\.001 m differs"):
        solve_dwell(
            surface,
            compute_preston_tif(PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01), 1e-13, 1e-3),
            force_N=FORCE,
            min_dwell_s_per_m2=100.0,
        )
    with pytest.raises(DwellError, match="must extend past the clear aperture by the TIF"):
        solve_dwell(_surface(lambda u, v: u, margin=-0.01), TIF, force_N=10, min_dwell_s_per_m2=1)
    with pytest.raises(DwellError, match=r"maximum dwell 10\.0 s/m\^2 must exceed the minimum"):
        solve_dwell(surface, TIF, force_N=FORCE, min_dwell_s_per_m2=100.0, max_dwell_s_per_m2=10.0)
    with pytest.raises(DwellError, match=r"dwell time tolerance 1\.5: must be in \[0, 1\)"):
        solve_dwell(surface, TIF, force_N=FORCE, min_dwell_s_per_m2=1.0, dwell_time_tolerance=1.5)
