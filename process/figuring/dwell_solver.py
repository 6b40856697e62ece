"""The dwell map: bounded least squares, matrix-free, on float32 FFT convolutions.

Find tau on the dwell region D (the clear aperture A widened by the TIF's radius) that
minimises the residual inside A, up to a free piston c (the extra uniform removal):

    min_{tau, c}  sum_A (z - F h^2 (K * tau) - c)^2 + mu sum_D |grad tau|^2 h^2 (scaled)
    subject to    tau_min <= tau <= tau_max on D, tau = 0 off D

z: the error [m]; K: the TIF per newton [m/(s N)]; F: the contact force [N]; h: the grid
spacing [m]; tau_min = 1 / (pitch feed_max) (the tool cannot pass faster than the highest
feed), tau_max = 1 / (pitch feed_min). c is eliminated exactly (the residual's mean over A
is removed), and the uniform removal on top of z is reported (`extra_removal_m`). The
smoothing term (Tikhonov on the gradient) has its corner where the TIF passes
`cutoff_fraction` of its DC response: there a TIF model uncertain by a few per cent (our
assumption) is as large as what it removes, and chasing that band costs hours of dwell that
rings around what the pad cannot reach (the 4D map: 14 h instead of 10 h).

The method (`_dwell_iterations`): a uniform dwell on D removes the same everywhere in A, so
it changes neither term: the optimum without bounds, by conjugate gradients, shifted down to
tau_min at its lowest node, is the optimum with the lower bound and the least dwell there.
Then the dwell-time trim: the largest further uniform reduction, clipped at tau_min, that
keeps the residual RMS within `dwell_time_tolerance` (1 %) of the optimum's (the dwell at D's
rim barely reaches A; on the benchmark's maps this saves 9-28 % of the dwell time). Only
where the optimum's spread exceeds tau_max - tau_min (both bounds bind), or without
smoothing (the optimum then rings in the TIF's null space), projected FISTA iterates on the
bounded problem. Each step is one convolution and one correlation by float32 FFT on a torus
of an FFT-friendly size, O(N log N); the final removal and residual are recomputed in
float64. Conjugate gradients need 45-145 steps (100 mm to 1 m maps, the 4D map) where
projected FISTA from the least dwell needed 300-600, and reach lsq_linear's objective to
1e-6 (tested).

Why this and not RIFTA's thresholded inverse filter: the bounds are exact constraints here
(RIFTA reaches tau >= 0 only by adding piston and iterating), the objective is exactly the
residual inside A with the dwell outside A free (RIFTA needs its own edge extension), and any
TIF works, measured ones included. Why not scipy's L-BFGS-B on the same objective: its own
step (its Cauchy point over 1.4e5 bounds) took 56 ms per iteration on the 360 mm map at
1 mm, 4-5x the FFTs of an iteration (measured, unsmoothed objective).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from process.figuring._dwell_iterations import (
    DwellProblem,
    solve_conjugate_gradients,
    solve_projected_fista,
    trim_uniform_dwell,
)
from process.figuring.exceptions import DwellError
from process.figuring.surface_map import PlacedSurface
from process.figuring.tif import ToolInfluence

__all__ = [
    "DwellSolution",
    "FftConvolution",
    "compute_cutoff_rad_m",
    "compute_dwell_bounds",
    "compute_problem_scales",
    "solve_dwell",
]

FloatArray = NDArray[np.float64]
MAX_ITERATIONS = 600
"""Iteration limit of each phase by default (conjugate gradients stop on the tolerance after
45-130 steps on the benchmark's maps, 100 mm to 1 m)."""
RELATIVE_TOLERANCE = 1e-4
"""Stop when the objective falls by less than this fraction over 10 iterations."""
DWELL_TIME_TOLERANCE = 0.01
"""The residual RMS may exceed the optimum's by this fraction where less uniform dwell,
clipped at tau_min, saves dwell time (module docstring)."""
CUTOFF_FRACTION = 0.05
"""Default smoothing corner: where the TIF passes 5 % (a 30 mm period for the default head)."""


def compute_dwell_bounds(
    pitch_m: float, feed_min_m_s: float, feed_max_m_s: float
) -> tuple[float, float]:
    """(tau_min, tau_max) = (1 / (p v_max), 1 / (p v_min)) [s/m^2]."""
    for key, value in (
        ("path.pitch_m", pitch_m),
        ("planner.feed_min_m_s", feed_min_m_s),
        ("planner.feed_max_m_s", feed_max_m_s),
    ):
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise DwellError(f"{key} = {value!r}: must be > 0")
    if feed_min_m_s > feed_max_m_s:
        raise DwellError(
            f"planner.feed_min_m_s = {feed_min_m_s} m/s exceeds planner.feed_max_m_s = "
            f"{feed_max_m_s} m/s"
        )
    return 1.0 / (pitch_m * feed_max_m_s), 1.0 / (pitch_m * feed_min_m_s)


class FftConvolution:
    """y = K * x cropped to x's N x N grid ("same"), and its adjoint, by real FFTs.

    The adjoint of a "same" convolution with an odd kernel is the "same" convolution with the
    kernel turned by 180 degrees (a correlation). `circular=True` convolves on the N x N
    torus instead (no padding, ~25 % fewer points on the 400 mm map): equal to the "same"
    convolution wherever the kernel does not reach across the grid's edge, which holds in
    the solver (x lives on the dwell region, the aperture's disc widened by the TIF's
    radius, and the grid extends past it).
    """

    def __init__(
        self, kernel: FloatArray, n: int, dtype: type = np.float64, *, circular: bool = False
    ) -> None:
        k = kernel.shape[0]
        if kernel.shape != (k, k) or k % 2 == 0 or (circular and k > n):
            raise DwellError(f"TIF kernel of shape {kernel.shape}: must be square, odd, <= grid")
        self.n, self.offset, self.circular = n, (k - 1) // 2, circular
        self.dtype = dtype
        kernel = np.asarray(kernel, dtype=dtype)
        if circular:
            self.size = [scipy.fft.next_fast_len(n, real=True)] * 2
            wrapped: np.ndarray = np.zeros(self.size, dtype=dtype)
            wrapped[:k, :k] = kernel
            wrapped = np.roll(wrapped, (-self.offset, -self.offset), axis=(0, 1))
            self.spectrum = scipy.fft.rfft2(wrapped, workers=-1)
            self.turned = np.conj(self.spectrum)
        else:
            self.size = [scipy.fft.next_fast_len(n + k - 1, real=True)] * 2
            self.spectrum = scipy.fft.rfft2(kernel, self.size, workers=-1)
            self.turned = scipy.fft.rfft2(kernel[::-1, ::-1], self.size, workers=-1)

    def _apply(self, x: FloatArray, spectrum: np.ndarray) -> FloatArray:
        x = np.asarray(x, dtype=self.dtype)
        full = scipy.fft.irfft2(
            scipy.fft.rfft2(x, self.size, workers=-1) * spectrum, self.size, workers=-1
        )
        c, n = (0 if self.circular else self.offset), self.n
        return full[c : c + n, c : c + n]

    def forward(self, x: FloatArray) -> FloatArray:
        """(K * x)[i] = sum_j K[i - j + c] x[j] on the N x N grid."""
        return self._apply(x, self.spectrum)

    def adjoint(self, y: np.ndarray) -> FloatArray:
        """x'[j] = sum_i K[i - j + c] y[i] on the N x N grid."""
        return self._apply(y, self.turned)


@dataclass(frozen=True, kw_only=True, eq=False)
class DwellSolution:
    """The dwell map and what it is predicted to leave.

    Attributes:
        u_m, v_m: The grid's axes (the surface's) [m].
        dwell_s_per_m2: tau on the grid, 0 off the dwell region [s/m^2].
        region: The dwell region's nodes (the aperture widened by the TIF radius).
        removal_m: F h^2 (K * tau) on the grid [m].
        residual_m: Error minus removal, piston removed, inside the aperture (NaN outside) [m].
        initial_rms_m, initial_pv_m: Of the error over the aperture [m].
        residual_rms_m, residual_pv_m: Of the residual over the aperture [m].
        extra_removal_m: Mean removal over the aperture beyond what brings every point down to
            the lowest one (the uniform removal the minimum dwell forces) [m].
        process_time_s: sum tau h^2 over the region: the dwell's total [s].
        min_dwell_s_per_m2, max_dwell_s_per_m2: The bounds used [s/m^2].
        force_N: The contact force assumed [N].
        iterations: Solver iterations (conjugate gradients plus projected ones).
        solve_time_s: The solver's wall time [s].
        converged: The solver stopped on its tolerance, not on the iteration limit.
        optimum_residual_rms_m: The residual RMS of the unbounded optimum with the least
            uniform dwell, before the dwell-time trim (module docstring); NaN without
            smoothing [m].
        projected_iterations: Projected FISTA iterations (0 unless both bounds bind, or
            without smoothing).
    """

    u_m: FloatArray
    v_m: FloatArray
    dwell_s_per_m2: FloatArray
    region: NDArray[np.bool_]
    removal_m: FloatArray
    residual_m: FloatArray
    initial_rms_m: float
    initial_pv_m: float
    residual_rms_m: float
    residual_pv_m: float
    extra_removal_m: float
    process_time_s: float
    min_dwell_s_per_m2: float
    max_dwell_s_per_m2: float | None
    force_N: float
    iterations: int
    solve_time_s: float
    converged: bool
    optimum_residual_rms_m: float = math.nan
    projected_iterations: int = 0


def compute_cutoff_rad_m(tif: ToolInfluence, fraction: float) -> float:
    """Lowest spatial frequency where the TIF's transfer envelope falls below `fraction` [rad/m].

    The envelope at |k| is the largest |K^(k')| / K^(0) over |k'| >= |k| on a padded FFT, so
    the cutoff is where the TIF stops passing that fraction for good.
    """
    n = max(512, 4 * tif.rate_m_per_s_per_N.shape[0])
    spectrum = np.abs(scipy.fft.rfft2(tif.rate_m_per_s_per_N, (n, n)))
    spectrum /= spectrum[0, 0]
    fx = scipy.fft.fftfreq(n, tif.step_m)
    fy = scipy.fft.rfftfreq(n, tif.step_m)
    radius = np.hypot(*np.meshgrid(fx, fy, indexing="ij"))
    # The envelope passes the fraction up to the farthest frequency that passes it itself.
    return 2 * math.pi * float(radius[spectrum >= fraction].max())


def compute_problem_scales(
    z: FloatArray, tif: ToolInfluence, force_N: float, cutoff_fraction: float
) -> tuple[float, float, float]:
    """The solver's scaling: (z_s [m], tau_s [s/m^2], mu [-]).

    The objective is 0.5/(n_A z_s^2) |P(g tau_s K x - z)|^2 + 0.5 mu |D x|^2 in x = tau / tau_s,
    tau_s = z_s / (F V) (one unit of x removes z_s = std(z)); the smoothing's weight
    mu = alpha^2 / (n_A (k_c h)^2) equals the data term's curvature alpha^2 / n_A at k_c.
    """
    z_scale = max(float(np.std(z)), 1e-15)
    tau_scale = z_scale / (force_N * tif.volume_rate_m3_per_s_per_N)
    if cutoff_fraction > 0:
        k_c = compute_cutoff_rad_m(tif, cutoff_fraction)
        mu = cutoff_fraction**2 / (z.size * (k_c * tif.step_m) ** 2)
    else:
        mu = 0.0
    return z_scale, tau_scale, mu


def solve_dwell(
    surface: PlacedSurface,
    tif: ToolInfluence,
    *,
    force_N: float,
    min_dwell_s_per_m2: float,
    max_dwell_s_per_m2: float | None = None,
    cutoff_fraction: float = CUTOFF_FRACTION,
    max_iterations: int = MAX_ITERATIONS,
    dwell_time_tolerance: float = DWELL_TIME_TOLERANCE,
) -> DwellSolution:
    """Solve the bounded dwell problem (module docstring) on the surface's grid.

    Args:
        surface: The error on its grid, which must extend past the aperture by the TIF radius.
        tif: The TIF per newton on the same spacing.
        force_N: Contact force [N].
        min_dwell_s_per_m2: The lower bound on tau [s/m^2].
        max_dwell_s_per_m2: The upper bound on tau (None: none) [s/m^2].
        cutoff_fraction: The smoothing's corner: the dwell's gradient is penalised as much as
            the residual at the frequency where the TIF passes this fraction (0: none).
        max_iterations: Iteration limit of each phase.
        dwell_time_tolerance: How much the residual RMS may exceed the optimum's (a
            fraction) to save uniform dwell (module docstring; 0: the optimum itself).
    """
    clock = time.perf_counter()
    h = surface.step_m
    if not (math.isfinite(force_N) and force_N > 0):
        raise DwellError(f"force {force_N!r} N: must be > 0 [N]")
    tau_min = float(min_dwell_s_per_m2)
    if not (math.isfinite(tau_min) and tau_min >= 0):
        raise DwellError(f"minimum dwell {tau_min!r} s/m^2: must be >= 0 [s/m^2]")
    tau_max = math.inf if max_dwell_s_per_m2 is None else float(max_dwell_s_per_m2)
    if not tau_max > tau_min:
        raise DwellError(
            f"maximum dwell {tau_max!r} s/m^2 must exceed the minimum {tau_min} s/m^2 "
            "(planner.feed_min_m_s < planner.feed_max_m_s)"
        )
    if not 0.0 <= cutoff_fraction < 1.0:
        raise DwellError(f"cutoff fraction {cutoff_fraction!r}: must be in [0, 1)")
    if not 0.0 <= dwell_time_tolerance < 1.0:
        raise DwellError(f"dwell time tolerance {dwell_time_tolerance!r}: must be in [0, 1)")
    setup = build_dwell_problem(surface, tif, force_N=force_N, cutoff_fraction=cutoff_fraction)
    problem, region = setup.problem, setup.region
    tau_scale, z_scale, mu = setup.tau_scale, setup.z_scale, setup.problem.mu
    region_t, aperture_t = problem.region, problem.aperture
    aperture = surface.aperture
    z = surface.error_m[aperture]
    n_u, n_v = region.shape
    lower, upper = tau_min / tau_scale, tau_max / tau_scale
    # The start: tau_min plus the dwell that would remove z - min z with a point-like TIF
    # (right at low frequencies, where conjugate gradients converge slowest).
    x = np.where(region_t, np.float32(lower), np.float32(0.0))
    x[aperture_t] += (z - z.min()) / z_scale
    if mu == 0:
        # Without smoothing the TIF's null space makes the unbounded optimum ring (on the 4D
        # map its least uniform dwell is 58 h instead of 14 h): the bounded iterations from
        # the least dwell, which never add uniform dwell, are the regularisation.
        x, iterations, converged = solve_projected_fista(
            problem, x, lower, upper, max_iterations, RELATIVE_TOLERANCE
        )
        projected_iterations, optimum_rms = iterations, math.nan
    else:
        x, _, iterations, converged = solve_conjugate_gradients(
            problem, x, max_iterations, RELATIVE_TOLERANCE
        )
        optimum = np.where(region_t, x - x[region_t].min() + np.float32(lower), np.float32(0))
        optimum_rms = problem.residual_rms(optimum) * z_scale
        x = trim_uniform_dwell(problem, x, lower, dwell_time_tolerance)
        projected_iterations = 0
        if float(x[region_t].max()) > upper:  # the spread exceeds the bounds: both bind
            x, projected_iterations, projected_converged = solve_projected_fista(
                problem, x, lower, upper, max_iterations, RELATIVE_TOLERANCE
            )
            iterations += projected_iterations
            converged = converged and projected_converged
    x = x[:n_u, :n_v]
    # Bounds exact again after float32 rounding.
    dwell = np.where(region, np.clip(x.astype(np.float64) * tau_scale, tau_min, tau_max), 0.0)
    operator = FftConvolution(tif.rate_m_per_s_per_N, n_u)
    removal = force_N * h * h * operator.forward(dwell)
    residual = np.full(region.shape, np.nan)
    values = z - removal[aperture]
    values -= values.mean()
    residual[aperture] = values
    return DwellSolution(
        u_m=surface.u_m,
        v_m=surface.v_m,
        dwell_s_per_m2=dwell,
        region=region,
        removal_m=removal,
        residual_m=residual,
        initial_rms_m=surface.rms_m,
        initial_pv_m=surface.pv_m,
        residual_rms_m=float(np.sqrt(np.mean(values**2))),
        residual_pv_m=float(np.ptp(values)),
        extra_removal_m=float(np.mean(removal[aperture] - z) + z.min()),
        process_time_s=float(np.sum(dwell) * h * h),
        min_dwell_s_per_m2=tau_min,
        max_dwell_s_per_m2=None if math.isinf(tau_max) else tau_max,
        force_N=float(force_N),
        iterations=iterations,
        solve_time_s=time.perf_counter() - clock,
        converged=converged,
        optimum_residual_rms_m=optimum_rms,
        projected_iterations=projected_iterations,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class DwellSetup:
    """The scaled problem `solve_dwell` iterates on (also the benchmark's explicit matrix).

    Attributes:
        problem: The objective on the padded float32 torus.
        region: The dwell region on the map's grid.
        z_scale: The error's unit z_s [m].
        tau_scale: The dwell's unit tau_s [s/m^2].
    """

    problem: DwellProblem
    region: NDArray[np.bool_]
    z_scale: float
    tau_scale: float


def build_dwell_problem(
    surface: PlacedSurface,
    tif: ToolInfluence,
    *,
    force_N: float,
    cutoff_fraction: float = CUTOFF_FRACTION,
) -> DwellSetup:
    """The dwell region and the scaled objective (module docstring) on an FFT-sized torus."""
    h = surface.step_m
    if abs(tif.step_m - h) > 1e-9 * h:
        raise DwellError(f"TIF spacing {tif.step_m} m differs from the map's grid {h} m")
    u, v = np.meshgrid(surface.u_m, surface.v_m, indexing="ij")
    reach = float(np.max(np.hypot(u, v)[surface.aperture])) + tif.radius_m
    region = np.hypot(u, v) <= reach + 1e-9
    if np.any(region[[0, -1], :]) or np.any(region[:, [0, -1]]):
        raise DwellError(
            f"the grid (±{surface.u_m[-1]:.4f} m) must extend past the clear aperture by the "
            f"TIF radius ({tif.radius_m:.4f} m) and one node"
        )
    aperture = surface.aperture
    z = surface.error_m[aperture]
    gain = force_N * h * h
    peak = float(tif.rate_m_per_s_per_N.max())
    z_scale, tau_scale, mu = compute_problem_scales(z, tif, force_N, cutoff_fraction)
    # The iterations run in float32 on x = tau / tau_s and e = residual / z_s (halves the
    # memory traffic; the objective needs ~1e-4 relative), on a torus of an FFT-friendly
    # size with the grid in its corner (valid: the grid extends past the region, so the
    # kernel never reaches across); the result is recomputed in float64.
    shape = (
        scipy.fft.next_fast_len(u.shape[0], real=True),
        scipy.fft.next_fast_len(u.shape[1], real=True),
    )
    if min(shape) < tif.rate_m_per_s_per_N.shape[0]:
        raise DwellError(f"TIF kernel of shape {tif.rate_m_per_s_per_N.shape}: exceeds the grid")
    region_t, aperture_t = np.zeros(shape, bool), np.zeros(shape, bool)
    region_t[: u.shape[0], : u.shape[1]] = region
    aperture_t[: u.shape[0], : u.shape[1]] = aperture
    z_unit = np.zeros(shape, np.float32)
    z_unit[aperture_t] = z / z_scale
    problem = DwellProblem(
        tif.rate_m_per_s_per_N / peak,
        shape,
        region_t,
        aperture_t,
        z_unit,
        gain * tau_scale * peak / z_scale,
        mu,
    )
    return DwellSetup(problem=problem, region=region, z_scale=z_scale, tau_scale=tau_scale)
