"""Heights in metres as a CSV grid (rows of comma-separated numbers) or a .npy array.

Neither format carries a pixel pitch: `[figuring] pixel_size_m` gives it. Empty CSV cells and
NaN are invalid pixels.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers._raw import NUMERIC_KINDS, RawSurface, finish_raw_surface

__all__ = ["read_csv_grid", "read_npy_array"]


def read_csv_grid(path: str | Path) -> RawSurface:
    """A CSV grid of heights [m], row 0 at the top."""
    source = str(path)
    try:
        data = np.genfromtxt(path, delimiter=",", dtype=np.float64, comments="#")
    except (OSError, ValueError) as exc:
        raise MeasuredSurfaceError(f"{source}: not a CSV grid of numbers ({exc})") from None
    return finish_raw_surface(
        np.atleast_2d(data),
        pixel_size_m=None,
        file_units="m",
        file_format="csv_grid",
        path=path,
        key="grid",
    )


def read_npy_array(path: str | Path) -> RawSurface:
    """A 2-D .npy array of heights [m], row 0 at the top."""
    source = str(path)
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise MeasuredSurfaceError(f"{source}: not a .npy array ({exc})") from None
    if data.dtype.kind not in NUMERIC_KINDS:  # complex lost its imaginary part with a warning
        raise MeasuredSurfaceError(f"{source}: array of {data.dtype}: must hold real numbers [m]")
    return finish_raw_surface(
        data, pixel_size_m=None, file_units="m", file_format="npy", path=path, key="array"
    )
