"""Dwell solver speed (issue 12's benchmark), measured side by side.

- The FFT solver (`process.figuring.dwell_solver.solve_dwell`, defaults) against
  `scipy.optimize.lsq_linear` (trf, lsmr) on the explicit sparse matrix of the very objective
  the solver iterates on (`DwellProblem.build_explicit_system`: data rows over the aperture,
  a free piston column, the same smoothing rows, the same lower bound tau_min and no upper
  one) for a 100 mm aperture at 2 mm, 5 seeds (`--fine`: at 1 mm, 1 seed).
  Times: the FFT solver's is its whole call (problem set-up, iterations, float64 recompute),
  after one warm-up call that loads its numba kernels (the cold first call is printed too);
  lsq_linear's is its solve alone, the matrix build shown beside it and excluded from the
  ratio (the ratio including it is printed as well). BLAS is pinned to 1 thread before numpy
  loads (`--blas-threads N` to change it): lsq_linear's sparse products do not use BLAS, its
  dense vector work is too small to gain from threads, and on this shared 2-core machine
  unpinned threads only contend. The ratio is stated per seed and as the worst over the
  seeds where lsq_linear converged; seeds where it stopped on its iteration limit (200) are
  listed apart.
- The FFT solver alone on a 400 mm map at 1 mm and on a 1 m map at 1 mm (10^6 pixels).
Maps: low-order Zernike terms plus a mid-frequency ripple.
Run: `.venv/bin/python benchmarks/bench_dwell.py` (`--quick`: one seed of the 100 mm case).
"""

from __future__ import annotations

import os
import sys

_THREADS = sys.argv[sys.argv.index("--blas-threads") + 1] if "--blas-threads" in sys.argv else "1"
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = _THREADS

import time  # noqa: E402
from typing import NamedTuple  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import lsq_linear  # noqa: E402

from process.figuring.dwell_solver import build_dwell_problem, solve_dwell  # noqa: E402
from process.figuring.surface_map import PlacedSurface  # noqa: E402
from process.figuring.tif import compute_preston_tif  # noqa: E402
from process.removal import PlanetaryHead  # noqa: E402

HEAD = PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01)
FORCE_N = 10.0
TAU_MIN = 4000.0  # 5 mm pitch at 50 mm/s [s/m^2]


def synthetic_surface(radius_m: float, step_m: float, seed: int, tif_radius_m: float):
    """Astigmatism, coma, spherical (~20 nm RMS) and a 60-100 mm ripple (~2 nm) on a disc."""
    rng = np.random.default_rng(seed)
    a = rng.normal(0.0, 1.0, 4) * 20e-9
    period, angle = rng.uniform(0.06, 0.1), rng.uniform(0, np.pi)

    def error(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        x, y = u / radius_m, v / radius_m
        r2 = x * x + y * y
        return (
            a[0] * (x * x - y * y)
            + a[1] * 2 * x * y
            + a[2] * (3 * r2 - 2) * x
            + a[3] * (6 * r2 * r2 - 6 * r2 + 1)
            + 3e-9 * np.cos(2 * np.pi * (u * np.cos(angle) + v * np.sin(angle)) / period)
        )

    return PlacedSurface.on_disc(
        error,
        radius_m=radius_m,
        half_width_m=radius_m + tif_radius_m + 2 * step_m,
        step_m=step_m,
        file_format="-",
    )


class LsqResult(NamedTuple):
    build_s: float
    solve_s: float
    rms_m: float
    objective: float
    process_time_s: float
    status: str
    converged: bool


def explicit_lsq(surface: PlacedSurface, tif) -> LsqResult:
    """lsq_linear on the explicit matrix of the solver's own objective (module docstring)."""
    clock = time.perf_counter()
    setup = build_dwell_problem(surface, tif, force_N=FORCE_N)
    problem = setup.problem
    matrix, target = problem.build_explicit_system()
    build_s = time.perf_counter() - clock
    n_x = matrix.shape[1] - 1
    lower = np.concatenate([np.full(n_x, TAU_MIN / setup.tau_scale), [-np.inf]])
    clock = time.perf_counter()
    result = lsq_linear(
        matrix,
        target,
        bounds=(lower, np.full(n_x + 1, np.inf)),
        lsq_solver="lsmr",
        lsmr_tol="auto",
        max_iter=200,
    )
    solve_s = time.perf_counter() - clock
    x = result.x[:n_x]
    data = matrix[: problem.n_a, :n_x] @ x - target[: problem.n_a]
    residual = (data - data.mean()) * np.sqrt(problem.n_a) * setup.z_scale
    return LsqResult(
        build_s=build_s,
        solve_s=solve_s,
        rms_m=float(np.sqrt(np.mean(residual**2))),
        objective=0.5 * float(np.sum((matrix @ result.x - target) ** 2)),
        process_time_s=float(np.sum(x) * setup.tau_scale * surface.step_m**2),
        status=f"{result.nit} it, status {result.status}",
        converged=result.status > 0,
    )


def objective_of(surface: PlacedSurface, tif, dwell: np.ndarray) -> float:
    """The scaled objective f at a dwell map (the same f lsq_linear reports)."""
    setup = build_dwell_problem(surface, tif, force_N=FORCE_N)
    x = np.zeros(setup.problem.shape, np.float32)
    n_u, n_v = dwell.shape
    x[:n_u, :n_v] = dwell / setup.tau_scale
    return setup.problem.value_gradient(x)[0]


def compare(step_m: float, seeds: range) -> None:
    tif = compute_preston_tif(HEAD, 1e-13, step_m)
    print(f"100 mm aperture at {step_m * 1e3:g} mm (BLAS threads: {_THREADS}):")
    ratios: list[tuple[float, int]] = []
    unconverged: list[tuple[float, int]] = []
    for seed in seeds:
        surface = synthetic_surface(0.05, step_m, seed, tif.radius_m)
        clock = time.perf_counter()
        ours = solve_dwell(surface, tif, force_N=FORCE_N, min_dwell_s_per_m2=TAU_MIN)
        t_ours = time.perf_counter() - clock
        lsq = explicit_lsq(surface, tif)
        f_ours = objective_of(surface, tif, ours.dwell_s_per_m2)
        ratio = lsq.solve_s / t_ours
        print(
            f"  seed {seed}: initial {ours.initial_rms_m * 1e9:6.2f} nm RMS, "
            f"grid {surface.u_m.size}^2, {int(ours.region.sum())} dwell nodes\n"
            f"    FFT solver  {t_ours:7.3f} s, {ours.iterations} it: residual "
            f"{ours.residual_rms_m * 1e9:.4f} nm (optimum {ours.optimum_residual_rms_m * 1e9:.4f}"
            f" before the dwell-time trim), objective {f_ours:.6e}, dwell "
            f"{ours.process_time_s:6.0f} s\n"
            f"    lsq_linear  {lsq.solve_s:7.2f} s (+ {lsq.build_s:.2f} s matrix build; "
            f"{lsq.status}): residual {lsq.rms_m * 1e9:.4f} nm, objective "
            f"{lsq.objective:.6e}, dwell {lsq.process_time_s:6.0f} s\n"
            f"    -> {ratio:5.0f}x faster ({(lsq.solve_s + lsq.build_s) / t_ours:.0f}x "
            f"with the build), residual {ours.residual_rms_m / lsq.rms_m - 1:+.1%} of "
            f"lsq_linear's, dwell time {ours.process_time_s / lsq.process_time_s - 1:+.1%}"
        )
        (ratios if lsq.converged else unconverged).append((ratio, seed))
    load = os.getloadavg()
    if ratios:
        worst = min(ratios)
        print(
            f"  worst over the {len(ratios)} seeds where lsq_linear converged: "
            f"{worst[0]:.0f}x (seed {worst[1]})"
        )
    for ratio, seed in unconverged:
        print(f"  seed {seed}: lsq_linear stopped on its iteration limit ({ratio:.0f}x)")
    print(f"  load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores")


def large(radius_m: float) -> None:
    tif = compute_preston_tif(HEAD, 1e-13, 1e-3)
    surface = synthetic_surface(radius_m, 1e-3, 0, tif.radius_m)
    clock, cpu = time.perf_counter(), time.process_time()
    solution = solve_dwell(surface, tif, force_N=FORCE_N, min_dwell_s_per_m2=TAU_MIN)
    elapsed, cpu = time.perf_counter() - clock, time.process_time() - cpu
    print(
        f"{2 * radius_m * 1e3:.0f} mm map at 1 mm ({surface.u_m.size}^2 grid, "
        f"{int(surface.aperture.sum())} aperture nodes): {elapsed:.2f} s wall, {cpu:.2f} s CPU "
        f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores), "
        f"{solution.iterations} it, {solution.initial_rms_m * 1e9:.2f} -> "
        f"{solution.residual_rms_m * 1e9:.4f} nm RMS (optimum "
        f"{solution.optimum_residual_rms_m * 1e9:.4f}), dwell {solution.process_time_s:.0f} s"
    )


def warm_up() -> None:
    """One small solve: loads the numba kernels (compiled on a first run, then cached)."""
    tif = compute_preston_tif(HEAD, 1e-13, 2e-3)
    clock = time.perf_counter()
    solve_dwell(
        synthetic_surface(0.05, 2e-3, 99, tif.radius_m),
        tif,
        force_N=FORCE_N,
        min_dwell_s_per_m2=TAU_MIN,
    )
    print(
        f"warm-up: the first solve in this process {time.perf_counter() - clock:.3f} s (numba "
        "kernels loaded; every time below is after it)"
    )


if __name__ == "__main__":
    warm_up()
    if "--quick" not in sys.argv:
        large(0.2)
        large(0.5)
    compare(2e-3, range(5 if "--quick" not in sys.argv else 1))
    if "--fine" in sys.argv:  # lsq_linear at 1 mm: ~4x the unknowns of 2 mm
        compare(1e-3, range(1))
