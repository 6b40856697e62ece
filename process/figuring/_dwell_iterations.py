"""The dwell solver's iterations: the scaled objective on an FFT-sized torus, and its solvers.

The objective (`dwell_solver`'s docstring) in x = tau / tau_s, on a float32 grid the size of
the FFT (the map's grid padded with zeros, so no FFT pads or crops):

    f(x) = 0.5 / n_A |C (g K * x - z)|^2_A + 0.5 mu sum_pairs (x_a - x_b)^2

(C removes the mean over the aperture A: the free piston; the pairs are neighbouring nodes
both on the dwell region D; x = 0 off D). f is quadratic, and a uniform dwell on D changes
neither term (every aperture node's TIF lies inside D, so it removes the same everywhere in
A): the minimisers form a line along the uniform dwell.

- `solve_conjugate_gradients`: the minimiser of f without bounds, by conjugate gradients on
  the normal equations (one convolution and one correlation a step, the step length exact
  for a quadratic). On the benchmark's maps it needs 50-130 steps where projected FISTA
  needed 300-600 and still stopped short of the optimum.
- `trim_uniform_dwell`: x minus the largest uniform dwell whose clipped map
  max(x - c, lower) keeps the residual RMS within a tolerance of the optimum's. (c = the
  optimum's minimum minus `lower` gives the least dwell at the optimum itself; the dwell at
  the rim of D barely reaches A, and clipping it there saves 5-20 % of dwell time.)
- `solve_projected_fista`: the bounded problem when both bounds bind (the optimum's spread
  exceeds tau_max - tau_min), warm-started from the clipped optimum; and without smoothing,
  from the least dwell (`dwell_solver`'s docstring says why).
Elementwise work is in numba kernels (one pass each, sums in float64).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
import scipy.sparse
from numba import njit

__all__ = [
    "DwellProblem",
    "solve_conjugate_gradients",
    "solve_projected_fista",
    "trim_uniform_dwell",
]

WINDOW = 10
"""Both solvers stop when f fell by at most `tolerance` f over the last `WINDOW` steps."""
REFRESH = 50
"""Conjugate gradients recompute the true gradient every `REFRESH` steps (float32 drift)."""
THREADED_FFT_NODES = 400 * 400
"""FFTs use every core from this many nodes on; below, threads cost more than they save."""


class DwellProblem:
    """f(x), its gradient and its Hessian's product on the padded float32 torus.

    Args:
        kernel: The TIF scaled to its peak, (2k+1) x (2k+1), centred.
        shape: The torus (the FFT's size), at least the map's grid.
        region, aperture: Boolean masks on the torus (the map's grid in its top-left corner).
        z_unit: The error / z_s on the torus (0 off the aperture).
        gain: Removal of one unit of x through the peak-scaled kernel, in units of z_s.
        mu: The smoothing's weight.
    """

    def __init__(
        self,
        kernel: np.ndarray,
        shape: tuple[int, int],
        region: np.ndarray,
        aperture: np.ndarray,
        z_unit: np.ndarray,
        gain: float,
        mu: float,
    ) -> None:
        k = kernel.shape[0]
        self.kernel = np.asarray(kernel, dtype=float)
        wrapped = np.zeros(shape, dtype=np.float32)
        wrapped[:k, :k] = kernel
        wrapped = np.roll(wrapped, (-(k // 2), -(k // 2)), axis=(0, 1))
        self.workers = -1 if shape[0] * shape[1] >= THREADED_FFT_NODES else 1
        self.spectrum = scipy.fft.rfft2(wrapped, workers=self.workers)
        self.turned = np.conj(self.spectrum)
        self.shape = shape
        self.region, self.aperture = region, aperture
        self.z_unit = z_unit.astype(np.float32)
        self.zeros = np.zeros(shape, dtype=np.float32)
        self.gain, self.mu = float(gain), float(mu)
        self.dc_gain = self.gain * float(kernel.sum())  # the largest transfer (kernel >= 0)
        self.n_a = int(aperture.sum())
        self.products = 0

    def _convolve(self, x: np.ndarray, spectrum: np.ndarray) -> np.ndarray:
        w = self.workers
        return scipy.fft.irfft2(
            scipy.fft.rfft2(x, workers=w) * spectrum, s=self.shape, workers=w, overwrite_x=True
        )

    def error(self, x: np.ndarray, target: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """The error e = C (g K * x - target) on A (0 elsewhere) and e.e; target: z / z_s."""
        e = self._convolve(x, self.spectrum)
        target = self.z_unit if target is None else target
        return e, _centre_on_aperture(e, target, self.aperture, self.gain)

    def _gradient_of(self, x: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray]:
        self.products += 1
        e, squares = self.error(x, target)
        adjoint = self._convolve(e, self.turned)
        smoothing = _finish_gradient(adjoint, self.gain / self.n_a, x, self.region, self.mu)
        return 0.5 * squares / self.n_a + smoothing, adjoint

    def value_gradient(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """f(x) and its gradient (0 off the region)."""
        return self._gradient_of(x, self.z_unit)

    def hessian_product(self, p: np.ndarray) -> np.ndarray:
        """H p (0 off the region)."""
        return self._gradient_of(p, self.zeros)[1]

    def residual_rms(self, x: np.ndarray) -> float:
        """RMS of the residual over the aperture, in units of z_s."""
        return math.sqrt(self.error(x)[1] / self.n_a)

    def build_explicit_system(self) -> tuple[scipy.sparse.csr_matrix, np.ndarray]:
        """The objective as 0.5 |M [x_D, c] - b|^2, M explicit and sparse (checks, benchmarks).

        Columns: x on the region's nodes (row-major order), then the piston c (free, in units
        of z_s); rows: one per aperture node (the kernel's support), then one per smoothing
        pair. With c at its optimum, 0.5 |M [x, c] - b|^2 = f(x).
        """
        kernel, c = self.kernel, self.kernel.shape[0] // 2
        column = np.full(self.shape, -1)
        column[self.region] = np.arange(int(self.region.sum()))
        row = np.full(self.shape, -1)
        row[self.aperture] = np.arange(self.n_a)
        ai, aj = np.nonzero(self.aperture)
        rows, cols, values = [], [], []
        for di in range(-c, c + 1):  # removal at node i from dwell at node i - d: K[d + c]
            for dj in range(-c, c + 1):
                if kernel[di + c, dj + c] <= 0:
                    continue
                source = column[ai - di, aj - dj]  # never wraps: the grid extends past D
                keep = source >= 0
                rows.append(row[ai[keep], aj[keep]])
                cols.append(source[keep])
                values.append(np.full(int(keep.sum()), kernel[di + c, dj + c]))
        n_x, scale = int(self.region.sum()), self.gain / math.sqrt(self.n_a)
        data = scipy.sparse.csr_matrix(
            (np.concatenate(values) * scale, (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.n_a, n_x),
        )
        pairs = [
            (column[:-1, :][both], column[1:, :][both])
            for both in [(column[:-1, :] >= 0) & (column[1:, :] >= 0)]
        ] + [
            (column[:, :-1][both], column[:, 1:][both])
            for both in [(column[:, :-1] >= 0) & (column[:, 1:] >= 0)]
        ]
        first = np.concatenate([p[0] for p in pairs])
        second = np.concatenate([p[1] for p in pairs])
        m, weight = first.size, math.sqrt(self.mu)
        smooth = scipy.sparse.csr_matrix(
            (
                np.concatenate([np.full(m, weight), np.full(m, -weight)]),
                (np.concatenate([np.arange(m), np.arange(m)]), np.concatenate([second, first])),
            ),
            shape=(m, n_x),
        )
        piston = np.full((self.n_a, 1), 1.0 / math.sqrt(self.n_a))
        matrix = scipy.sparse.vstack(
            [
                scipy.sparse.hstack([data, piston]),
                scipy.sparse.hstack([smooth, scipy.sparse.csr_matrix((m, 1))]),
            ]
        ).tocsr()
        target = np.concatenate([self.z_unit[self.aperture] / math.sqrt(self.n_a), np.zeros(m)])
        return matrix, target


def solve_conjugate_gradients(
    problem: DwellProblem, x: np.ndarray, max_iterations: int, tolerance: float
) -> tuple[np.ndarray, float, int, bool]:
    """Minimise f without bounds from x: (x, f(x), iterations, converged on the tolerance)."""
    x = x.copy()
    value, g = problem.value_gradient(x)
    r = -g
    p = r.copy()
    rr = _dot(r, r)
    history = [value]
    for iteration in range(1, max_iterations + 1):
        hp = problem.hessian_product(p)
        curvature = _dot(p, hp)
        if not curvature > 0 or rr == 0:  # f is flat along p: already the optimum
            return x, value, iteration - 1, True
        alpha = rr / curvature
        rr_next = _step(x, r, p, hp, alpha)
        value -= 0.5 * alpha * rr
        if iteration % REFRESH == 0:  # the recurrence's r drifts in float32
            value, g = problem.value_gradient(x)
            np.negative(g, out=r)
            rr_next = _dot(r, r)
        history.append(value)
        if len(history) > WINDOW and history[-WINDOW - 1] - value <= tolerance * abs(value):
            value = problem.value_gradient(x)[0]
            return x, value, iteration, True
        _direction(p, r, rr_next / rr)
        rr = rr_next
    value = problem.value_gradient(x)[0]
    return x, value, max_iterations, False


def trim_uniform_dwell(
    problem: DwellProblem, x: np.ndarray, lower: float, rms_tolerance: float
) -> np.ndarray:
    """max(x - c, lower) on the region for the largest c keeping the RMS within the tolerance.

    x is shifted first so that its minimum on the region is `lower` (the least uniform dwell
    at the same objective), then c is found by bisection (14 halvings of [0, max - lower]).
    """
    region = problem.region
    x = np.where(region, x - np.float32(x[region].min() - lower), np.float32(0.0))
    limit = problem.residual_rms(x) * (1.0 + rms_tolerance)
    low, high = 0.0, float(x[region].max()) - lower
    best = x
    for _ in range(14):
        c = 0.5 * (low + high)
        trial = np.where(region, np.maximum(x - np.float32(c), np.float32(lower)), np.float32(0))
        if problem.residual_rms(trial) <= limit:
            low, best = c, trial
        else:
            high = c
    return best


def solve_projected_fista(
    problem: DwellProblem,
    x: np.ndarray,
    lower: float,
    upper: float,
    max_iterations: int,
    tolerance: float,
) -> tuple[np.ndarray, int, bool]:
    """Projected accelerated gradient (FISTA, Beck & Teboulle 2009) with adaptive restart.

    Restart (O'Donoghue & Candes 2015): the momentum is dropped when f rises. The step is
    1 / L with L = (g K^(0))^2 / n_A + 8 mu (a kernel >= 0 transfers most at k = 0, and the
    discrete Laplacian's largest eigenvalue is 8).
    """
    f32 = np.float32
    step = f32(1.0 / (problem.dc_gain**2 / problem.n_a + 8.0 * problem.mu))
    low, high = f32(lower), f32(min(upper, float(np.finfo(np.float32).max)))
    region = problem.region
    x = np.where(region, np.clip(x, low, high), f32(0.0))
    y, t, previous = x.copy(), 1.0, math.inf
    history: list[float] = []
    for iteration in range(1, max_iterations + 1):
        value, g = problem.value_gradient(y)
        if value > previous:  # restart the momentum
            t, y = 1.0, x.copy()
            value, g = problem.value_gradient(y)
        x_next = np.where(region, np.clip(y - step * g, low, high), f32(0.0))
        t_next = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * t * t))
        y = x_next + f32((t - 1.0) / t_next) * (x_next - x)
        x, t, previous = x_next, t_next, value
        history.append(value)
        if len(history) > WINDOW and history[-WINDOW - 1] - value <= tolerance * value:
            return x, iteration, True
    return x, max_iterations, False


@njit(cache=True, nogil=True)
def _centre_on_aperture(values, z, aperture, gain):  # pragma: no cover - numba
    """In place: gain values - z on the aperture minus its mean there, 0 elsewhere; e.e."""
    n, m = values.shape
    total, count = 0.0, 0
    for i in range(n):
        for j in range(m):
            if aperture[i, j]:
                d = gain * values[i, j] - z[i, j]
                values[i, j] = d
                total += d
                count += 1
            else:
                values[i, j] = 0.0
    mean = total / max(count, 1)
    squares = 0.0
    for i in range(n):
        for j in range(m):
            if aperture[i, j]:
                d = values[i, j] - mean
                values[i, j] = d
                squares += d * d
    return squares


@njit(cache=True, nogil=True)
def _finish_gradient(adjoint, scale, x, region, mu):  # pragma: no cover - numba
    """In place: scale adjoint + mu D^T D x on the region, 0 off it; 0.5 mu |D x|^2."""
    n, m = x.shape
    squares = 0.0
    for i in range(n):
        for j in range(m):
            if not region[i, j]:
                adjoint[i, j] = 0.0
                continue
            xi = x[i, j]
            smooth = 0.0
            if i > 0 and region[i - 1, j]:
                smooth += xi - x[i - 1, j]
            if j > 0 and region[i, j - 1]:
                smooth += xi - x[i, j - 1]
            if i + 1 < n and region[i + 1, j]:
                d = x[i + 1, j] - xi
                smooth -= d
                squares += d * d
            if j + 1 < m and region[i, j + 1]:
                d = x[i, j + 1] - xi
                smooth -= d
                squares += d * d
            adjoint[i, j] = scale * adjoint[i, j] + mu * smooth
    return 0.5 * mu * squares


@njit(cache=True, nogil=True)
def _dot(a, b):  # pragma: no cover - numba
    total = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            total += float(a[i, j]) * float(b[i, j])
    return total


@njit(cache=True, nogil=True)
def _step(x, r, p, hp, alpha):  # pragma: no cover - numba
    """In place: x += alpha p, r -= alpha H p; returns r.r."""
    a = np.float32(alpha)
    total = 0.0
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            x[i, j] += a * p[i, j]
            r[i, j] -= a * hp[i, j]
            total += float(r[i, j]) * float(r[i, j])
    return total


@njit(cache=True, nogil=True)
def _direction(p, r, beta):  # pragma: no cover - numba
    """In place: p = r + beta p."""
    b = np.float32(beta)
    for i in range(p.shape[0]):
        for j in range(p.shape[1]):
            p[i, j] = r[i, j] + b * p[i, j]
