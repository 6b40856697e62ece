"""4D Technology 4Sight HDF5 (.h5): `measurement0/genraw/data`, heights in waves.

The group `measurement0/genraw` carries `height_units` (b"wv": waves; also nm, um, mm),
`wavelength` (b"632.8 nm") and `xpix` (the pixel pitch, b"0.391 mm"), `aspect` (the pixels'
height over width, 1 for square pixels). Invalid pixels hold the float32 maximum or NaN.

`lut_type = "opd"` says the values are optical path difference (the wavefront), and `wedge`
is 4Sight's factor from it to the surface (0.5 for a surface in reflection: the light meets
the error twice). The reader keeps the file's values and reports the factor
(`RawSurface.surface_factor`); the job applies it (`[figuring] apply_wedge`, default true).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers._raw import (
    RawSurface,
    check_factor,
    check_wavelength_m,
    finish_raw_surface,
    parse_length_m,
    read_dataset,
)

__all__ = ["read_4d_h5"]

DATASET = "measurement0/genraw/data"
GROUP = "measurement0/genraw"
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _text(value: object) -> str:
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", errors="replace").strip()
    return str(value).strip()


def read_4d_h5(path: str | Path) -> RawSurface:
    """Read a 4Sight HDF5 measurement, heights converted to metres."""
    import h5py  # only where an HDF5 file is read

    source = str(path)
    try:
        with h5py.File(path, "r") as f:
            if DATASET not in f:
                raise MeasuredSurfaceError(
                    f"{source}: no dataset {DATASET!r}: not a 4D 4Sight measurement"
                )
            data = read_dataset(f[DATASET], source=source, key=DATASET)
            attrs = {k: _text(v) for k, v in f[GROUP].attrs.items()}
    except OSError as exc:
        raise MeasuredSurfaceError(f"{source}: not a readable HDF5 file ({exc})") from None
    units = attrs.get("height_units", "")
    if units.lower() in ("wv", "waves", "wave"):
        if "wavelength" not in attrs:
            raise MeasuredSurfaceError(
                f"{source}: {GROUP} height_units = {units!r} but no wavelength attribute"
            )
        key = f"{GROUP} wavelength"
        wavelength = parse_length_m(attrs["wavelength"], source=source, key=key)
        check_wavelength_m(wavelength, source=source, key=key)
        scale, described = wavelength, f"waves of {wavelength * 1e9:.4g} nm"
    elif units.lower() in ("nm", "um", "mm", "m"):
        scale = parse_length_m(f"1 {units}", source=source, key=f"{GROUP} height_units")
        described = units
    else:
        raise MeasuredSurfaceError(
            f"{source}: {GROUP} height_units = {units!r}: must be one of wv, nm, um, mm, m"
        )
    aspect = check_factor(attrs.get("aspect") or 1.0, source=source, key=f"{GROUP} aspect")
    if abs(aspect - 1.0) > 1e-6:
        raise MeasuredSurfaceError(
            f"{source}: {GROUP} aspect = {aspect:g}: only square pixels (aspect 1) are supported"
        )
    pixel = (
        parse_length_m(attrs["xpix"], source=source, key=f"{GROUP} xpix")
        if attrs.get("xpix")
        else None
    )
    factor = 1.0
    if attrs.get("lut_type", "").lower() == "opd" and attrs.get("wedge"):
        factor = check_factor(attrs["wedge"], source=source, key=f"{GROUP} wedge")
    data[(data >= 0.999999 * FLOAT32_MAX) | ~np.isfinite(data)] = np.nan
    return finish_raw_surface(
        data * scale,
        pixel_size_m=pixel,
        file_units=described,
        file_format="4d_h5",
        path=path,
        key=DATASET,
        surface_factor=factor,
    )
