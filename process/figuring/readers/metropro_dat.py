"""Zygo MetroPro binary (.dat), read by prysm's `read_zygo_dat`.

prysm (0.21.1, the last release, 2022) parses the big-endian header (formats 1-3: the
intensity and phase ("connected") arrays' sizes, the interferometric scale factor, the
wavelength, the obliquity, the phase resolution, the lateral resolution [m]) and returns
the phase in nm with NaN at invalid pixels; it works with numpy 2.4 (tests write files the
way MetroPro does and read them back). It is imported only here, when a .dat is read.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers._raw import (
    RawSurface,
    check_factor,
    check_wavelength_m,
    finish_raw_surface,
)

__all__ = ["read_metropro_dat"]

MAGIC_NUMBERS = (0x881B036F, 0x881B0370, 0x881B0371)
"""Header formats 1, 2 and 3."""


def read_metropro_dat(path: str | Path) -> RawSurface:
    """Read a MetroPro .dat measurement, heights converted to metres."""
    source = str(path)
    try:
        with open(path, "rb") as stream:
            head = stream.read(4)
    except OSError as exc:
        raise MeasuredSurfaceError(f"{source}: cannot be read ({exc})") from None
    magic = struct.unpack(">I", head)[0] if len(head) == 4 else None
    if magic not in MAGIC_NUMBERS:
        shown = "none" if magic is None else f"{magic:#010x}"
        raise MeasuredSurfaceError(
            f"{source}: magic number {shown}: not a MetroPro .dat file "
            f"(expected one of {', '.join(f'{m:#010x}' for m in MAGIC_NUMBERS)})"
        )
    with warnings.catch_warnings():  # prysm 0.21 imports pkg_resources, which warns on stderr
        warnings.simplefilter("ignore", UserWarning)
        from prysm.io import read_zygo_dat

    try:
        result = read_zygo_dat(str(path))
    except (struct.error, ValueError, KeyError) as exc:
        raise MeasuredSurfaceError(f"{source}: malformed MetroPro .dat file ({exc})") from None
    meta = result["meta"]
    # The phase is already heights (prysm applied these): a zero or negative one zeroed or
    # inverted the map silently.
    check_wavelength_m(float(meta["wavelength"]), source=source, key="header wavelength")
    for name in ("scale_factor", "obliquity_factor"):
        check_factor(meta.get(name, 1.0), source=source, key=f"header {name}")
    resolution = float(meta.get("lateral_resolution", 0.0) or 0.0)
    return finish_raw_surface(
        result["phase"] * 1e-9,
        pixel_size_m=resolution if resolution > 0 else None,
        file_units=f"MetroPro phase counts (wavelength {meta['wavelength'] * 1e9:.4g} nm)",
        file_format="metropro_dat",
        path=path,
        key="phase",
    )
