"""A measured map placed on the workpiece, resampled onto the figuring grid, terms removed.

Placement (the issue's convention): the map's centre pixel lies on the workpiece centre;
column j -> u' = (j - (ncols - 1)/2) p, row i -> v' = ((nrows - 1)/2 - i) p (row 0 at the
top, +v, as instruments display it). `flip_v` negates v' first; then the map is turned by
`rotation_rad` about the workpiece normal (from +u towards +v): (u, v) = R(theta) (u', +-v').

The grid is the removal map's (`process.removal.compute_removal_map`: nodes k h, k = -n..n,
axis 0 = u, axis 1 = v), so predicted removal and target share their nodes. Where the grid is
coarser than the map the heights are first low-passed by a Gaussian of the variance of a
grid cell's mean (sigma = h / sqrt(12)), normalised over the valid pixels, so the grid sees
each cell's average instead of aliasing sub-cell structure; then bilinear interpolation.
A node is valid where its four surrounding pixels are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers import RawSurface

__all__ = [
    "MAX_ERROR_PV_M",
    "MAX_INVALID_FRACTION",
    "MAX_PIXEL_SIZE_M",
    "TERMS",
    "PlacedSurface",
    "SurfacePlacement",
    "grid_axis",
    "place_surface",
]

FloatArray = NDArray[np.float64]
TERMS = ("piston", "tilt", "power")
MAX_PIXEL_SIZE_M = 0.1
"""Largest pixel pitch, the file's or `figuring.pixel_size_m` [m] (a pitch of 1 m made a map
999 m wide)."""
MAX_ERROR_PV_M = 1e-4
"""Largest peak to valley of the placed error over the clear aperture [m]. Figuring removes
nanometres to micrometres; a map of 100 um PV (days of dwell at the default head's rate) is
one read in the wrong unit (heights in nm taken as metres) or with a wrong scale."""
MAX_INVALID_FRACTION = 0.01
"""Largest fraction of the clear aperture's nodes that may be invalid (dropouts); they are
filled from the nearest valid node and counted in the report. More is an error."""


@dataclass(frozen=True, kw_only=True)
class SurfacePlacement:
    """Where a measured map sits on the workpiece, and what is removed from it.

    Attributes:
    clear_aperture_radius_m: Radius of the clear aperture, centred on the workpiece [m].
    pixel_size_m: Pixel pitch; overrides the file's, required where the file has none [m].
    rotation_rad: Turn of the map about the workpiece normal, +u towards +v [rad].
    flip_v: Mirror the map's rows (v' -> -v') before turning it.
    remove_terms: Terms fitted by least squares over the clear aperture and removed.
    """

    clear_aperture_radius_m: float
    pixel_size_m: float | None = None
    rotation_rad: float = 0.0
    flip_v: bool = False
    remove_terms: tuple[str, ...] = field(default=("piston", "tilt"))

    def __post_init__(self) -> None:
        r = self.clear_aperture_radius_m
        if isinstance(r, bool) or not isinstance(r, int | float) or not 0 < r <= 5.0:
            raise MeasuredSurfaceError(
                f"figuring.clear_aperture_radius_m = {r!r}: must be in (0, 5] [m]"
            )
        p = self.pixel_size_m
        if p is not None and (
            isinstance(p, bool) or not isinstance(p, int | float) or not 0 < p <= 0.1
        ):
            raise MeasuredSurfaceError(f"figuring.pixel_size_m = {p!r}: must be in (0, 0.1] [m]")
        t = self.rotation_rad
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            raise MeasuredSurfaceError(f"figuring.rotation_rad = {t!r}: must be a finite number")
        if not isinstance(self.flip_v, bool):
            raise MeasuredSurfaceError(f"figuring.flip_v = {self.flip_v!r}: must be true or false")
        unknown = [term for term in self.remove_terms if term not in TERMS]
        if unknown or len(set(self.remove_terms)) != len(self.remove_terms):
            raise MeasuredSurfaceError(
                f"figuring.remove_terms = {list(self.remove_terms)!r}: each at most once, "
                f"from {list(TERMS)}"
            )


@dataclass(frozen=True, kw_only=True, eq=False)
class PlacedSurface:
    """The surface error on the figuring grid.

    Attributes:
        u_m, v_m: Grid axes [m] (axis 0 of `error_m` is u).
        error_m: Height error inside the clear aperture after the removed terms, NaN
            outside [m].
        aperture: The clear aperture's nodes.
        removed_terms: Fitted coefficient of each removed term: piston [m], tilt_u and
            tilt_v [m/m], power [m at the aperture's edge, of (rho/R)^2].
        filled_nodes: Invalid nodes inside the aperture filled from their nearest neighbour.
        raw: The map as read.
        pixel_size_m: The pixel pitch used [m].
    """

    u_m: FloatArray
    v_m: FloatArray
    error_m: FloatArray
    aperture: NDArray[np.bool_]
    removed_terms: dict[str, float]
    filled_nodes: int
    raw: RawSurface
    pixel_size_m: float

    @classmethod
    def on_disc(
        cls,
        error: Callable[[FloatArray, FloatArray], FloatArray],
        *,
        radius_m: float,
        half_width_m: float,
        step_m: float,
        removed_terms: dict[str, float] | None = None,
        file_format: str = "synthetic",
        source: str = "synthetic",
    ) -> PlacedSurface:
        """A surface given as a function of (u, v) [m] on a clear aperture of `radius_m`.

        The grid is `grid_axis(half_width_m, step_m)` on both axes; NaN outside the aperture.
        For tests, benchmarks and synthetic studies (no file was read).
        """
        axis = grid_axis(half_width_m, step_m)
        u, v = np.meshgrid(axis, axis, indexing="ij")
        aperture = np.hypot(u, v) <= radius_m
        raw = RawSurface(
            heights_m=np.zeros((2, 2)),
            pixel_size_m=step_m,
            file_units="m",
            file_format=file_format,
            source=source,
        )
        return cls(
            u_m=axis,
            v_m=axis.copy(),
            error_m=np.where(aperture, error(u, v), np.nan),
            aperture=aperture,
            removed_terms=dict(removed_terms or {}),
            filled_nodes=0,
            raw=raw,
            pixel_size_m=step_m,
        )

    @property
    def step_m(self) -> float:
        """Grid spacing [m]."""
        return float(self.u_m[1] - self.u_m[0])

    @property
    def rms_m(self) -> float:
        """RMS of the error over the aperture [m]."""
        values = self.error_m[self.aperture]
        return float(np.sqrt(np.mean((values - values.mean()) ** 2)))

    @property
    def pv_m(self) -> float:
        """Peak to valley over the aperture [m]."""
        values = self.error_m[self.aperture]
        return float(values.max() - values.min())


def grid_axis(half_width_m: float, step_m: float) -> FloatArray:
    """The removal map's axis: k h for k = -n..n, n = ceil(half_width / h) [m]."""
    n = math.ceil(half_width_m / step_m - 1e-9)
    return np.asarray(np.arange(-n, n + 1) * step_m, dtype=np.float64)


def place_surface(
    raw: RawSurface, placement: SurfacePlacement, *, half_width_m: float, step_m: float
) -> PlacedSurface:
    """Place `raw` on the workpiece and sample it on the grid of `half_width_m`, `step_m`."""
    from scipy import ndimage

    pixel = placement.pixel_size_m if placement.pixel_size_m is not None else raw.pixel_size_m
    if pixel is None:
        raise MeasuredSurfaceError(
            f"{raw.source}: the file gives no pixel size: set figuring.pixel_size_m [m]"
        )
    if placement.pixel_size_m is None and not 0.0 < pixel <= MAX_PIXEL_SIZE_M:
        raise MeasuredSurfaceError(
            f"{raw.source}: the file's pixel size {pixel!r} m must be in (0, "
            f"{MAX_PIXEL_SIZE_M:g}] [m]; set figuring.pixel_size_m if the file's is wrong"
        )
    radius = placement.clear_aperture_radius_m
    if half_width_m < radius:
        raise MeasuredSurfaceError(
            f"grid half width {half_width_m} m is smaller than the clear aperture {radius} m"
        )
    rows, cols = raw.heights_m.shape
    axis = grid_axis(half_width_m, step_m)
    u, v = np.meshgrid(axis, axis, indexing="ij")
    aperture = np.hypot(u, v) <= radius + 1e-12
    c, s = math.cos(placement.rotation_rad), math.sin(placement.rotation_rad)
    u_map = c * u + s * v
    v_map = -s * u + c * v
    if placement.flip_v:
        v_map = -v_map
    col = u_map / pixel + (cols - 1) / 2
    row = (rows - 1) / 2 - v_map / pixel
    inside_map = (col >= 0) & (col <= cols - 1) & (row >= 0) & (row <= rows - 1)
    if not np.all(inside_map[aperture]):
        half_u, half_v = (cols - 1) / 2 * pixel, (rows - 1) / 2 * pixel
        raise MeasuredSurfaceError(
            f"{raw.source}: the map ({cols} x {rows} pixels of {pixel * 1e3:.4g} mm: "
            f"±{half_u * 1e3:.1f} mm x ±{half_v * 1e3:.1f} mm) is smaller than "
            f"figuring.clear_aperture_radius_m = {radius} m"
        )
    valid = np.isfinite(raw.heights_m)
    heights = np.where(valid, raw.heights_m, 0.0)
    if step_m > pixel:
        sigma = step_m / math.sqrt(12.0) / pixel
        weight = ndimage.gaussian_filter(valid.astype(float), sigma, mode="constant")
        summed = ndimage.gaussian_filter(heights, sigma, mode="constant")
        heights = np.where(valid, summed / np.maximum(weight, 1e-12), 0.0)
    coords = np.stack([row[aperture], col[aperture]])
    values = ndimage.map_coordinates(heights, coords, order=1, mode="nearest")
    ok = ndimage.map_coordinates(valid.astype(float), coords, order=1, mode="nearest") > 1 - 1e-9
    bad = int(np.count_nonzero(~ok))
    if bad > MAX_INVALID_FRACTION * ok.size:
        raise MeasuredSurfaceError(
            f"{raw.source}: {bad} of {ok.size} nodes ({bad / ok.size:.1%}) of the clear aperture "
            f"(figuring.clear_aperture_radius_m = {radius} m) fall on invalid pixels: at most "
            f"{MAX_INVALID_FRACTION:.0%} may"
        )
    error = np.full(u.shape, np.nan)
    if bad:
        from scipy.spatial import cKDTree

        points = np.stack([u[aperture], v[aperture]], axis=1)
        _, nearest = cKDTree(points[ok]).query(points[~ok])
        values[~ok] = values[ok][nearest]
    values, removed = _remove_terms(
        values, u[aperture] / radius, v[aperture] / radius, placement.remove_terms, radius
    )
    pv = float(np.max(values) - np.min(values))
    if not pv <= MAX_ERROR_PV_M:
        raise MeasuredSurfaceError(
            f"{raw.source}: the measured error is {pv:.4g} m PV over the clear aperture (read "
            f"as {raw.file_units}): must be at most {MAX_ERROR_PV_M:g} m [m]; is the file's "
            "unit or scale wrong?"
        )
    error[aperture] = values
    return PlacedSurface(
        u_m=axis,
        v_m=axis.copy(),
        error_m=error,
        aperture=aperture,
        removed_terms=removed,
        filled_nodes=bad,
        raw=raw,
        pixel_size_m=float(pixel),
    )


def _remove_terms(
    values: FloatArray, x: FloatArray, y: FloatArray, terms: tuple[str, ...], radius_m: float
) -> tuple[FloatArray, dict[str, float]]:
    """Least-squares fit of the terms over the aperture's nodes; the values without them."""
    columns: list[FloatArray] = []
    names: list[str] = []
    scales: list[float] = []
    if "piston" in terms:
        columns.append(np.ones_like(x))
        names.append("piston")
        scales.append(1.0)
    if "tilt" in terms:
        columns += [x, y]
        names += ["tilt_u", "tilt_v"]
        scales += [1.0 / radius_m, 1.0 / radius_m]  # coefficient per unit u -> per metre
    if "power" in terms:
        columns.append(x * x + y * y)
        names.append("power")
        scales.append(1.0)
    if not columns:
        return values, {}
    basis = np.stack(columns, axis=1)
    coefficients, *_ = np.linalg.lstsq(basis, values, rcond=None)
    removed = {
        name: float(coef * scale)
        for name, coef, scale in zip(names, coefficients, scales, strict=True)
    }
    return values - basis @ coefficients, removed
