"""Zygo Mx / MetroPro HDF5 (.datx), read with h5py.

The surface is the first dataset of `Data/Surface` (Mx) or `Measurement/Surface` (older
files); its attributes: `Unit` (b"NanoMeters", b"MicroMeters", b"Meters" or b"Fringes"),
`No Data` (pixels at or above it are invalid), `Wavelength` [m], `Interferometric Scale
Factor` and `Obliquity Factor` (fringes -> height: h = fringes * S * O * lambda) and
`X Converter` (LateralCat, Parameters[1] = the pixel pitch [m]; 0 when not calibrated).
prysm's `read_zygo_datx` reads the same keys but rejects every unit but two and loses the
pixel pitch of Mx files; h5py on these few keys is simpler than adapting it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers._raw import (
    RawSurface,
    check_factor,
    check_wavelength_m,
    finish_raw_surface,
    read_dataset,
)

__all__ = ["read_zygo_datx"]

_UNITS_M = {"NanoMeters": 1e-9, "MicroMeters": 1e-6, "MilliMeters": 1e-3, "Meters": 1.0}


def _first(value: object) -> Any:
    array = np.asarray(value)
    return array.reshape(-1)[0] if array.size else None


def _text(value: object) -> str:
    value = _first(value)
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", errors="replace")
    return str(value)


def _number(value: object) -> float | None:
    """The attribute's first value as a float, None if it is not a number."""
    try:
        return float(np.asarray(_first(value), dtype=np.float64))
    except (TypeError, ValueError):
        return None


def _pixel_m(converter: object) -> float | None:
    """The pixel pitch of an `X Converter` (Parameters[1]) [m]; None if not calibrated.

    A converter of another shape (a scalar, text) is taken as no calibration: the job's
    `figuring.pixel_size_m` then gives the pitch.
    """
    if converter is None:
        return None
    try:
        parameters = np.asarray(np.asarray(converter).reshape(-1)[0][-1], dtype=float)
    except (IndexError, TypeError, ValueError, KeyError):
        return None
    if parameters.size < 2 or not (math.isfinite(parameters[1]) and parameters[1] > 0):
        return None
    return float(parameters[1])


def read_zygo_datx(path: str | Path) -> RawSurface:
    """Read a .datx measurement, heights converted to metres."""
    import h5py  # only where an HDF5 file is read

    source = str(path)
    try:
        with h5py.File(path, "r") as f:
            if "Data/Surface" in f and len(f["Data/Surface"]):
                key = f"Data/Surface/{next(iter(f['Data/Surface']))}"
            elif "Measurement/Surface" in f:
                key = "Measurement/Surface"
            else:
                raise MeasuredSurfaceError(
                    f"{source}: no Data/Surface or Measurement/Surface: not a Zygo .datx"
                )
            dataset = f[key]
            data = read_dataset(dataset, source=source, key=key)
            attrs = dict(dataset.attrs)
            pixel = _pixel_m(attrs.get("X Converter"))
    except OSError as exc:
        raise MeasuredSurfaceError(f"{source}: not a readable HDF5 file ({exc})") from None
    unit = _text(attrs.get("Unit", ""))
    if "No Data" in attrs:
        no_data = _number(attrs["No Data"])
        if no_data is None:
            raise MeasuredSurfaceError(
                f"{source}: {key} No Data = {attrs['No Data']!r}: must be a number"
            )
        data[data >= no_data] = np.nan
    if unit == "Fringes":
        for name in ("Wavelength", "Interferometric Scale Factor"):
            if name not in attrs:
                raise MeasuredSurfaceError(
                    f"{source}: {key} Unit = 'Fringes' but no {name!r} attribute"
                )
        wavelength = _number(attrs["Wavelength"])
        if wavelength is None:
            raise MeasuredSurfaceError(
                f"{source}: {key} Wavelength = {attrs['Wavelength']!r}: must be a number [m]"
            )
        check_wavelength_m(wavelength, source=source, key=f"{key} Wavelength")
        factor, obliquity = (
            check_factor(attrs.get(name, [1.0]), source=source, key=f"{key} {name}")
            for name in ("Interferometric Scale Factor", "Obliquity Factor")
        )
        scale = wavelength * factor * obliquity
        described = f"fringes of {wavelength * 1e9:.4g} nm (scale factor {factor:g})"
    elif unit in _UNITS_M:
        scale, described = _UNITS_M[unit], unit
    else:
        raise MeasuredSurfaceError(
            f"{source}: {key} Unit = {unit!r}: must be one of Fringes, {', '.join(_UNITS_M)}"
        )
    return finish_raw_surface(
        data * scale,
        pixel_size_m=pixel,
        file_units=described,
        file_format="zygo_datx",
        path=path,
        key=key,
    )
