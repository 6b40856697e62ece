"""Placement of a measured map on the workpiece, the clear aperture, removed terms, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers import RawSurface
from process.figuring.surface_map import SurfacePlacement, place_surface

PIXEL = 0.5e-3
ROWS, COLS = 161, 181  # 80 x 90 mm: not square, so rows and columns cannot be swapped


def _raw(function, *, pixel: float | None = PIXEL, rows: int = ROWS, cols: int = COLS):
    """A map whose pixel (i, j) holds function(u', v') at the issue's map coordinates."""
    j, i = np.meshgrid(np.arange(cols), np.arange(rows))
    u = (j - (cols - 1) / 2) * (PIXEL if pixel is None else pixel)
    v = ((rows - 1) / 2 - i) * (PIXEL if pixel is None else pixel)
    return RawSurface(
        heights_m=function(u, v), pixel_size_m=pixel, file_units="m", file_format="t", source="t"
    )


def _place(raw, **kwargs):
    kwargs.setdefault("remove_terms", ())
    placement = SurfacePlacement(clear_aperture_radius_m=0.035, **kwargs)
    return place_surface(raw, placement, half_width_m=0.04, step_m=1e-3)


def _nodes(placed):
    u, v = np.meshgrid(placed.u_m, placed.v_m, indexing="ij")
    return u[placed.aperture], v[placed.aperture]


def _function(u, v):
    return 1e-7 * u / 0.04 + 3e-8 * v / 0.04 + 2e-8 * (u * v) / 0.04**2


@pytest.mark.parametrize("rotation", [0.0, 0.3, -2.0])
@pytest.mark.parametrize("flip", [False, True])
def test_placement_follows_the_issues_convention(rotation: float, flip: bool) -> None:
    placed = _place(_raw(_function), rotation_rad=rotation, flip_v=flip)
    u, v = _nodes(placed)
    c, s = math.cos(rotation), math.sin(rotation)
    u_map, v_map = c * u + s * v, -s * u + c * v  # (u, v) = R(theta) (u', +-v')
    expected = _function(u_map, -v_map if flip else v_map)
    # Bilinear interpolation of a bilinear-in-(u, v) map: exact up to the u v term's rotation.
    np.testing.assert_allclose(placed.error_m[placed.aperture], expected, atol=2e-11)


def test_row_zero_is_at_the_top() -> None:
    placed = _place(_raw(lambda u, v: 1e-8 * v))
    _, v = _nodes(placed)
    top = placed.error_m[placed.aperture][np.argmax(v)]
    assert top > 0 and top == pytest.approx(1e-8 * v.max(), rel=1e-6)


def test_piston_tilt_and_power_are_removed_by_least_squares() -> None:
    def surface(u, v):
        return 5e-8 + 2e-6 * u - 1e-6 * v + 4e-8 * (u * u + v * v) / 0.035**2

    placed = _place(_raw(surface), remove_terms=("piston", "tilt", "power"))
    assert placed.rms_m < 1e-12
    assert placed.removed_terms["tilt_u"] == pytest.approx(2e-6, rel=1e-6)
    assert placed.removed_terms["tilt_v"] == pytest.approx(-1e-6, rel=1e-6)
    assert placed.removed_terms["power"] == pytest.approx(4e-8, rel=1e-4)
    only_tilt = _place(_raw(surface), remove_terms=("piston", "tilt"))
    assert only_tilt.rms_m > 1e-8  # the power is still there


def test_a_coarser_grid_sees_each_cells_mean() -> None:
    # A 1 mm ripple on 0.25 mm pixels, sampled on a 2 mm grid: aliased without the low-pass.
    def ripple(u, v):
        return 1e-8 * np.cos(2 * np.pi * u / 1e-3)

    raw = _raw(ripple, pixel=0.25e-3, rows=321, cols=361)
    placement = SurfacePlacement(clear_aperture_radius_m=0.035, remove_terms=())
    placed = place_surface(raw, placement, half_width_m=0.04, step_m=2e-3)
    assert np.max(np.abs(placed.error_m[placed.aperture])) < 0.05 * 1e-8


def test_isolated_dropouts_are_filled_and_counted() -> None:
    raw = _raw(lambda u, v: 1e-8 * u / 0.04)
    raw.heights_m[80, 90] = np.nan
    placed = _place(raw)
    assert placed.filled_nodes >= 1
    assert np.all(np.isfinite(placed.error_m[placed.aperture]))


def test_errors_name_the_file_key_and_value() -> None:
    with pytest.raises(
        MeasuredSurfaceError, match=r"smaller than figuring\.clear_aperture_radius_m = 0\.041"
    ):
        place_surface(
            _raw(_function),
            SurfacePlacement(clear_aperture_radius_m=0.041),
            half_width_m=0.05,
            step_m=1e-3,
        )
    with pytest.raises(MeasuredSurfaceError, match=r"no pixel size: set figuring\.pixel_size_m"):
        _place(_raw(_function, pixel=None))
    holes = _raw(_function)
    holes.heights_m[40:120, 50:130] = np.nan
    with pytest.raises(MeasuredSurfaceError, match=r"of the clear aperture .* invalid pixels"):
        _place(holes)
    with pytest.raises(MeasuredSurfaceError, match=r"remove_terms = \['piston', 'coma'\]"):
        SurfacePlacement(clear_aperture_radius_m=0.1, remove_terms=("piston", "coma"))
    with pytest.raises(MeasuredSurfaceError, match=r"clear_aperture_radius_m = -1"):
        SurfacePlacement(clear_aperture_radius_m=-1)
    with pytest.raises(MeasuredSurfaceError, match=r"pixel_size_m = 0"):
        SurfacePlacement(clear_aperture_radius_m=0.1, pixel_size_m=0)
    with pytest.raises(MeasuredSurfaceError, match=r"flip_v = 'yes'"):
        SurfacePlacement(clear_aperture_radius_m=0.1, flip_v="yes")  # type: ignore[arg-type]


def test_a_map_in_the_wrong_unit_or_pitch_is_named() -> None:
    # Heights in nanometres read as metres: 1e9 times the error (was refused only as "2 000
    # TiB of memory" for its dwell); the real map is well under the bound.
    nanometres = _raw(lambda u, v: 1e9 * _function(u, v))
    with pytest.raises(
        MeasuredSurfaceError,
        match=r"t: the measured error is [0-9.e+]+ m PV .*"
        r"at most 0\.0001 m \[m\]; is the file's unit or scale wrong",
    ):
        _place(nanometres)
    assert _place(_raw(_function)).pv_m < 1e-6
    # A pitch of 1 m from the file (a 161 m map; was accepted and run).
    metre = RawSurface(
        heights_m=np.zeros((ROWS, COLS)),
        pixel_size_m=1.0,
        file_units="m",
        file_format="t",
        source="t",
    )
    with pytest.raises(
        MeasuredSurfaceError,
        match=r"the file's pixel size 1\.0 m must be in "
        r"\(0, 0\.1\] \[m\]; set figuring\.pixel_size_m",
    ):
        _place(metre)
    assert _place(metre, pixel_size_m=PIXEL).pixel_size_m == PIXEL  # the job's pitch overrides
