"""Material removal by the Preston equation, dz/dt = k_p p v, for the planetary head.

The double-rotor head (paper Fig. 3): the revolution motor turns the pad's centre about the
tool axis at omega_rev on a circle of radius e (the eccentricity); the rotation motor, carried
by the revolving frame, turns the pad about its centre at omega_rot relative to that frame.
A workpiece point x (from the tool axis) under the pad moves relative to it at

    v(x, phi) = omega_rev z x x + omega_rot z x (x - c(phi)),   c(phi) = e (cos phi, sin phi)

so |v| = |(omega_rev + omega_rot) x - omega_rot c(phi)|. The pressure is the contact force over
the pad's area, p = F / (pi r_p^2) (a flat, uniformly loaded pad). The tool influence function
(TIF) is the removal rate per unit pressure averaged over the revolution phase,
TIF(x) = k_p <|v| [|x - c| <= r_p]>_phi, valid when a point stays under the pad for several
revolutions; the feed (mm/s) is neglected beside the pad's speed (m/s). The removal map is the
TIF convolved with the force-weighted dwell of the tool on the workpiece's (u, v) plane.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.fft
from numba import njit
from numpy.typing import NDArray

__all__ = [
    "PlanetaryHead",
    "RemovalMap",
    "compute_removal_map",
    "compute_removal_map_shared",
    "compute_tif_grid",
    "compute_tif_radial",
    "convolve_same",
    "deposit_bilinear",
]

FloatArray = NDArray[np.float64]
PHASES = 720
"""Revolution phases averaged in the grid TIF."""


@dataclass(frozen=True, kw_only=True)
class PlanetaryHead:
    """The planetary head's kinematics.

    Attributes:
        pad_radius_m: r_p [m].
        revolution_rad_s: omega_rev [rad/s].
        rotation_rad_s: omega_rot, relative to the revolving frame [rad/s].
        eccentricity_m: e [m].
    """

    pad_radius_m: float
    revolution_rad_s: float
    rotation_rad_s: float
    eccentricity_m: float

    @classmethod
    def from_rpm(
        cls, pad_radius_m: float, revolution_rpm: float, rotation_rpm: float, eccentricity_m: float
    ) -> PlanetaryHead:
        """From motor speeds in revolutions per minute."""
        return cls(
            pad_radius_m=pad_radius_m,
            revolution_rad_s=revolution_rpm * 2 * math.pi / 60.0,
            rotation_rad_s=rotation_rpm * 2 * math.pi / 60.0,
            eccentricity_m=eccentricity_m,
        )

    @property
    def reach_m(self) -> float:
        """Radius of the area the pad sweeps: e + r_p [m]."""
        return self.eccentricity_m + self.pad_radius_m

    @property
    def area_m2(self) -> float:
        """Pad area pi r_p^2 [m^2]."""
        return math.pi * self.pad_radius_m**2


def compute_tif_grid(head: PlanetaryHead, step_m: float) -> tuple[FloatArray, FloatArray]:
    """<|v| [under the pad]>_phi on a square grid centred on the tool axis [m/s].

    Returns the kernel (2n+1 x 2n+1) and its axis coordinates [m], both read-only: they are
    computed once per head and step in a process (~0.1 s each, and a run needs two maps; a
    sweep's worker, every case) and shared.
    """
    return _tif_grid(head, float(step_m))


@functools.lru_cache(maxsize=16)
def _tif_grid(head: PlanetaryHead, step_m: float) -> tuple[FloatArray, FloatArray]:
    n = math.ceil(head.reach_m / step_m) + 1
    axis = np.arange(-n, n + 1) * step_m
    x, y = np.meshgrid(axis, axis, indexing="ij")
    total = np.zeros_like(x)
    a = head.revolution_rad_s + head.rotation_rad_s
    b = head.rotation_rad_s
    r2 = head.pad_radius_m**2
    for phi in (np.arange(PHASES) + 0.5) * 2 * math.pi / PHASES:
        cx, cy = head.eccentricity_m * math.cos(phi), head.eccentricity_m * math.sin(phi)
        inside = (x - cx) ** 2 + (y - cy) ** 2 <= r2
        speed = np.hypot(a * x - b * cx, a * y - b * cy)
        total += np.where(inside, speed, 0.0)
    kernel = total / PHASES
    kernel.setflags(write=False)
    axis.setflags(write=False)
    return kernel, axis  # type: ignore[return-value]  # numpy stubs: floating[Any]


def compute_tif_radial(head: PlanetaryHead, radius_m: float) -> float:
    """The same average at distance rho from the axis, by quadrature over the phase [m/s].

    Under the pad where cos(psi) >= (rho^2 + e^2 - r_p^2) / (2 rho e); there
    |v|^2 = A^2 rho^2 + B^2 e^2 - 2 A B rho e cos(psi), A = omega_rev + omega_rot, B = omega_rot.
    """
    from scipy.integrate import quad

    rho, e, r = radius_m, head.eccentricity_m, head.pad_radius_m
    a = head.revolution_rad_s + head.rotation_rad_s
    b = head.rotation_rad_s
    if e == 0.0 or rho == 0.0:
        inside = (rho <= r) if e == 0.0 else (e <= r)
        return float(np.hypot(a * rho, b * e)) if inside else 0.0
    bound = (rho**2 + e**2 - r**2) / (2 * rho * e)
    if bound >= 1.0:
        return 0.0
    half = math.pi if bound <= -1.0 else math.acos(bound)
    value, _ = quad(
        lambda psi: math.sqrt(
            max(a * a * rho * rho + b * b * e * e - 2 * a * b * rho * e * math.cos(psi), 0.0)
        ),
        -half,
        half,
        epsabs=1e-12,
        epsrel=1e-10,
    )
    return value / (2 * math.pi)


class RemovalMap(NamedTuple):
    """Removal depth on a grid of the workpiece's (u, v) plane."""

    u_m: FloatArray
    v_m: FloatArray
    depth_m: FloatArray


def convolve_same(a: FloatArray, kernel: FloatArray) -> FloatArray:
    """2-D convolution of `a` with `kernel` by FFT, cropped to a's shape around its centre.

    scipy.signal.fftconvolve(a, kernel, mode="same") to round-off (test), without importing
    scipy.signal (~0.8 s of every run).
    """
    full = [n + k - 1 for n, k in zip(a.shape, kernel.shape, strict=True)]
    size = [scipy.fft.next_fast_len(n, real=True) for n in full]
    product = scipy.fft.rfftn(a, size) * scipy.fft.rfftn(kernel, size)
    result = scipy.fft.irfftn(product, size)
    start = [(f - n) // 2 for f, n in zip(full, a.shape, strict=True)]
    return result[start[0] : start[0] + a.shape[0], start[1] : start[1] + a.shape[1]]


def deposit_bilinear(uv_m: FloatArray, weight: FloatArray, axis_m: FloatArray) -> FloatArray:
    """Sum each sample's weight onto the four grid nodes around it, bilinearly.

    The grid is axis_m x axis_m (axis 0 = u, equally spaced); samples outside it, or of
    weight <= 0, are dropped. One pass per corner (all samples' first corners, then their
    second, ...), the order of one np.bincount over the four corners' concatenation, so the
    sums are the same to the last bit, without its ~170 B per sample of temporaries (1.2 GB
    on a 2 h job).
    """
    step = float(axis_m[1] - axis_m[0])
    uv = np.asarray(uv_m, dtype=np.float64)
    w = np.asarray(weight, dtype=np.float64)
    return _deposit_bilinear(uv, w, float(axis_m[0]), step, int(axis_m.size))


@njit(cache=True, nogil=True)
def _deposit_bilinear(uv, weight, origin, step, size):  # pragma: no cover - numba
    grid = np.zeros(size * size)
    for corner in range(4):
        for k in range(uv.shape[0]):
            gx = (uv[k, 0] - origin) / step
            gy = (uv[k, 1] - origin) / step
            if not (gx >= 0 and gy >= 0 and gx < size - 1 and gy < size - 1 and weight[k] > 0):
                continue
            i, j = np.intp(math.floor(gx)), np.intp(math.floor(gy))
            fx, fy = gx - i, gy - j
            node = i * size + j
            if corner == 0:
                grid[node] += weight[k] * ((1 - fx) * (1 - fy))
            elif corner == 1:
                grid[node + size] += weight[k] * (fx * (1 - fy))
            elif corner == 2:
                grid[node + 1] += weight[k] * ((1 - fx) * fy)
            else:
                grid[node + size + 1] += weight[k] * (fx * fy)
    return grid.reshape(size, size)


def compute_removal_map(
    head: PlanetaryHead,
    preston_m2_per_N: float,
    uv_m: FloatArray,
    force_N: FloatArray,
    dt_s: float,
    *,
    half_width_m: float,
    step_m: float = 1e-3,
) -> RemovalMap:
    """Removal depth of a tool at (u, v) with force F at each sample of length dt.

    The force-weighted dwell is deposited on the grid (bilinear), then convolved with the TIF:
    depth = k_p / (pi r_p^2) * (sum of F dt at each node) * TIF.
    """
    n = math.ceil(half_width_m / step_m)
    axis = np.asarray(np.arange(-n, n + 1) * step_m, dtype=np.float64)
    dwell = deposit_bilinear(uv_m, np.asarray(force_N, dtype=float) * dt_s, axis)
    kernel, _ = compute_tif_grid(head, step_m)
    depth = preston_m2_per_N / head.area_m2 * convolve_same(dwell, kernel)
    # The FFT leaves round-off of ~1e-16 of the peak where nothing was removed: clear it.
    depth[depth < 1e-12 * max(float(np.max(depth)), 0.0)] = 0.0
    return RemovalMap(axis, axis, depth)  # type: ignore[arg-type]  # numpy stubs: floating[Any]


_SHARED_MAPS: OrderedDict[bytes, RemovalMap] = OrderedDict()
SHARED_MAPS_KEPT = 4


def compute_removal_map_shared(
    head: PlanetaryHead,
    preston_m2_per_N: float,
    uv_m: FloatArray,
    force_N: FloatArray,
    dt_s: float,
    *,
    half_width_m: float,
    step_m: float = 1e-3,
) -> RemovalMap:
    """`compute_removal_map`, computed once per process for the same inputs (read-only).

    A job's ideal removal (the desired force along the plan) is the same in every case of a
    sweep that varies only the surface, the sensor or the gains: its worker computes it once.
    The inputs are identified by content (a BLAKE2 digest of the arrays and the parameters,
    ~2 ms for a 90 000-sample job), so a different plan or force profile never gets a stale map.
    """
    uv = np.ascontiguousarray(uv_m, dtype=np.float64)
    force = np.ascontiguousarray(force_N, dtype=np.float64)
    digest = hashlib.blake2b(digest_size=32)
    digest.update(repr((head, preston_m2_per_N, dt_s, half_width_m, step_m, uv.shape)).encode())
    digest.update(uv.data)  # the buffers themselves: no copy
    digest.update(force.data)
    key = digest.digest()
    found = _SHARED_MAPS.get(key)
    if found is not None:
        _SHARED_MAPS.move_to_end(key)
        return found
    result = compute_removal_map(
        head, preston_m2_per_N, uv, force, dt_s, half_width_m=half_width_m, step_m=step_m
    )
    for array in result:
        array.setflags(write=False)
    _SHARED_MAPS[key] = result
    while len(_SHARED_MAPS) > SHARED_MAPS_KEPT:
        _SHARED_MAPS.popitem(last=False)
    return result
