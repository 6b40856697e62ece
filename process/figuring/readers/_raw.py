"""The reader interface: a map of heights as the instrument wrote it, converted to metres."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from process.figuring.exceptions import MeasuredSurfaceError

__all__ = [
    "RawSurface",
    "check_factor",
    "check_wavelength_m",
    "finish_raw_surface",
    "parse_length_m",
    "read_dataset",
]

FloatArray = NDArray[np.float64]
_LENGTH_UNITS_M = {
    "nm": 1e-9,
    "um": 1e-6,
    "µm": 1e-6,
    "micron": 1e-6,
    "mm": 1e-3,
    "cm": 1e-2,
    "m": 1.0,
    "in": 0.0254,
}
_NUMBER_UNIT = re.compile(r"^\s*([-+0-9.eE]+)\s*([A-Za-zµ]+)\s*$")
WAVELENGTH_RANGE_M = (1e-7, 2e-5)
"""Wavelengths an interferometer measures with [m]: ultraviolet to the CO2 laser's 10.6 um."""
NUMERIC_KINDS = "iuf"
"""numpy dtype kinds of a height map: integers and reals (not bool, complex, text, records)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class RawSurface:
    """A measured map before placement.

    Attributes:
        heights_m: Heights, rows x columns, row 0 at the top as the instrument displays it;
            NaN where the instrument marked the pixel invalid [m].
        pixel_size_m: The file's pixel pitch, or None when the file has none [m].
        file_units: The file's own height unit, in words (e.g. "waves of 632.8 nm").
        file_format: Which reader read it (e.g. "4d_h5").
        source: The file's path.
        surface_factor: What the file says turns its values into surface heights: 4Sight's
            `wedge` for optical path difference (`lut_type = "opd"`: 0.5 for a surface
            measured in reflection, the wavefront error being twice the surface's); 1 where
            the file stores heights. Not applied to `heights_m`: the job decides
            (`[figuring] apply_wedge`).
    """

    heights_m: FloatArray
    pixel_size_m: float | None
    file_units: str
    file_format: str
    source: str
    surface_factor: float = 1.0

    def as_surface(self) -> RawSurface:
        """The map with `surface_factor` applied (heights of the surface itself)."""
        if self.surface_factor == 1.0:
            return self
        return replace(
            self,
            heights_m=self.heights_m * self.surface_factor,
            file_units=f"{self.file_units} of optical path difference x wedge "
            f"{self.surface_factor:g} (surface)",
            surface_factor=1.0,
        )


def parse_length_m(text: str | bytes, *, source: str, key: str) -> float:
    """A length such as b"0.391 mm" or "632.8 nm" in metres."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    match = _NUMBER_UNIT.match(str(text))
    unit = match.group(2).lower() if match else ""
    if match is None or unit not in _LENGTH_UNITS_M:
        raise MeasuredSurfaceError(
            f"{source}: {key} = {text!r}: not a length with a unit "
            f"(one of {', '.join(sorted(_LENGTH_UNITS_M))})"
        )
    try:
        value = float(match.group(1)) * _LENGTH_UNITS_M[unit]
    except ValueError:
        raise MeasuredSurfaceError(f"{source}: {key} = {text!r}: not a number") from None
    if not math.isfinite(value):
        raise MeasuredSurfaceError(f"{source}: {key} = {text!r}: not finite")
    return value


def check_wavelength_m(value: float, *, source: str, key: str) -> float:
    """`value` if it is a wavelength an interferometer uses (`WAVELENGTH_RANGE_M`) [m].

    A zero wavelength made every height 0 and a negative one turned the map upside down.
    """
    lo, hi = WAVELENGTH_RANGE_M
    if not (math.isfinite(value) and lo <= value <= hi):
        raise MeasuredSurfaceError(
            f"{source}: {key} = {value!r} m: must be a wavelength in [{lo:g}, {hi:g}] [m]"
        )
    return value


def check_factor(value: object, *, source: str, key: str, high: float = 10.0) -> float:
    """A positive finite scale factor (scale, obliquity, wedge, aspect) in (0, high]."""
    try:
        factor = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        factor = math.nan
    if not (math.isfinite(factor) and 0.0 < factor <= high):
        raise MeasuredSurfaceError(
            f"{source}: {key} = {value!r}: must be a number in (0, {high:g}]"
        )
    return factor


def read_dataset(node: object, *, source: str, key: str) -> np.ndarray:
    """An HDF5 dataset's values as float64, checked before they are read.

    Raises:
        MeasuredSurfaceError: `node` is a group, holds no real numbers (text, complex, bool,
            records), or would need more memory than the budget (a compressed map's pixels,
            not its file size, set that).
    """
    import h5py

    from process.resources import check_map_pixels

    if not isinstance(node, h5py.Dataset):
        raise MeasuredSurfaceError(f"{source}: {key} is a group, not a dataset of heights")
    if node.dtype.kind not in NUMERIC_KINDS:
        raise MeasuredSurfaceError(
            f"{source}: {key} holds {node.dtype}: must hold real numbers (the heights)"
        )
    check_map_pixels(int(node.size), f"{source}: {key}", MeasuredSurfaceError)
    return np.asarray(node[()], dtype=np.float64)


def finish_raw_surface(
    heights_m: np.ndarray,
    *,
    pixel_size_m: float | None,
    file_units: str,
    file_format: str,
    path: str | Path,
    key: str,
    surface_factor: float = 1.0,
) -> RawSurface:
    """Check the shape, the pixel size and that some pixel is valid; invalid pixels -> NaN."""
    source = str(path)
    heights = np.array(heights_m, dtype=np.float64)
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise MeasuredSurfaceError(
            f"{source}: {key} has shape {heights.shape}: must be a 2-D map of at least 2 x 2"
        )
    heights[~np.isfinite(heights)] = np.nan
    if not np.any(np.isfinite(heights)):
        raise MeasuredSurfaceError(
            f"{source}: {key}: all {heights.size} pixels are invalid (NaN or the no-data value)"
        )
    if pixel_size_m is not None and not (math.isfinite(pixel_size_m) and pixel_size_m > 0):
        raise MeasuredSurfaceError(
            f"{source}: pixel size {pixel_size_m!r} m from {key}: must be > 0 [m]"
        )
    return RawSurface(
        heights_m=heights,
        pixel_size_m=pixel_size_m,
        file_units=file_units,
        file_format=file_format,
        source=source,
        surface_factor=surface_factor,
    )
