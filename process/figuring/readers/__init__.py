"""Measured-surface readers: one module per format, each returning a `RawSurface` in metres.

`read_measured_surface` picks the reader by the file's extension.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers._raw import RawSurface, parse_length_m
from process.figuring.readers.fourd_h5 import read_4d_h5
from process.figuring.readers.grid_files import read_csv_grid, read_npy_array
from process.figuring.readers.metropro_dat import read_metropro_dat
from process.figuring.readers.zygo_datx import read_zygo_datx
from process.resources import check_map_file
from robot_description.schema.files import check_input_file

__all__ = [
    "READERS",
    "RawSurface",
    "parse_length_m",
    "read_4d_h5",
    "read_csv_grid",
    "read_measured_surface",
    "read_metropro_dat",
    "read_npy_array",
    "read_zygo_datx",
]

READERS: dict[str, Callable[[str | Path], RawSurface]] = {
    ".csv": read_csv_grid,
    ".dat": read_metropro_dat,
    ".datx": read_zygo_datx,
    ".h5": read_4d_h5,
    ".hdf5": read_4d_h5,
    ".npy": read_npy_array,
}
"""Reader by lower-case file extension."""


def read_measured_surface(path: str | Path) -> RawSurface:
    """Read a measured map by its extension (`READERS`)."""
    suffix = Path(path).suffix.lower()
    if suffix not in READERS:
        raise MeasuredSurfaceError(
            f"figuring.measured_surface_file = {str(path)!r}: unknown format {suffix!r} "
            f"(one of {', '.join(sorted(READERS))})"
        )
    key = "figuring.measured_surface_file"
    # A device, a FIFO or a folder is refused before a byte is read, a map too big for the
    # memory budget (--max-memory) before it is decoded.
    check_input_file(path, key, MeasuredSurfaceError)
    check_map_file(path, key, MeasuredSurfaceError)
    return READERS[suffix](path)
