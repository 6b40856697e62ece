"""Measured-surface readers on files written the instruments' way, and the real 4D file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from instrument_files import write_4d_h5, write_metropro_dat, write_zygo_datx

from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers import parse_length_m, read_measured_surface

REAL_4D = Path(__file__).resolve().parents[4] / "shared" / "data" / "measured_4d_sample.h5"
if not REAL_4D.is_file():  # from a worktree: /work/shared
    REAL_4D = Path("/work/shared/data/measured_4d_sample.h5")
WAVE_M = 632.79999999999995e-9


def _map(rows: int = 7, cols: int = 9, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 0.1, (rows, cols))


def test_4d_heights_in_waves_become_metres_with_invalid_pixels_nan(tmp_path: Path) -> None:
    waves = _map()
    waves[2, 3] = np.nan
    write_4d_h5(tmp_path / "m.h5", waves)
    raw = read_measured_surface(tmp_path / "m.h5")
    expected = waves.astype(np.float32).astype(float) * WAVE_M
    np.testing.assert_allclose(raw.heights_m, expected, rtol=1e-12, equal_nan=True)
    assert np.isnan(raw.heights_m[2, 3]) and np.count_nonzero(np.isnan(raw.heights_m)) == 1
    assert raw.pixel_size_m == pytest.approx(0.391027025001e-3, rel=1e-12)
    assert raw.file_units == "waves of 632.8 nm"


def test_4d_heights_in_nanometres(tmp_path: Path) -> None:
    write_4d_h5(tmp_path / "m.h5", _map() * 100, height_units=b"nm")
    raw = read_measured_surface(tmp_path / "m.h5")
    np.testing.assert_allclose(raw.heights_m, (_map() * 100).astype(np.float32) * 1e-9, rtol=1e-6)


def test_the_real_4d_measurement() -> None:
    raw = read_measured_surface(REAL_4D)
    assert raw.heights_m.shape == (1004, 999)
    assert raw.pixel_size_m == pytest.approx(0.391027e-3, rel=1e-6)
    valid = raw.heights_m[np.isfinite(raw.heights_m)]
    # Heights of the order of a wave, not 1e38: the float32-maximum pixels are invalid.
    assert 0 < np.count_nonzero(np.isnan(raw.heights_m)) < 0.01 * raw.heights_m.size
    assert np.max(np.abs(valid)) < 2 * WAVE_M


def test_datx_nanometres_and_fringes(tmp_path: Path) -> None:
    heights_nm = _map() * 50
    heights_nm[0, 0] = np.nan
    write_zygo_datx(tmp_path / "a.datx", heights_nm, pixel_m=0.25e-3)
    raw = read_measured_surface(tmp_path / "a.datx")
    np.testing.assert_allclose(raw.heights_m, heights_nm * 1e-9, rtol=1e-12, equal_nan=True)
    assert raw.pixel_size_m == pytest.approx(0.25e-3)
    fringes = _map()
    write_zygo_datx(tmp_path / "b.datx", fringes, unit="Fringes", scale_factor=0.5)
    raw = read_measured_surface(tmp_path / "b.datx")
    np.testing.assert_allclose(raw.heights_m, fringes * 0.5 * 632.8e-9, rtol=1e-12)
    assert raw.file_units.startswith("fringes")


@pytest.mark.parametrize(("phase_res", "factor"), [(0, 4096), (1, 32768), (2, 131072)])
def test_metropro_dat_by_prysm(tmp_path: Path, phase_res: int, factor: int) -> None:
    counts = np.random.default_rng(phase_res).integers(-20000, 20000, (6, 8))
    counts[1, 2] = 2147483640  # invalid
    write_metropro_dat(tmp_path / "m.dat", counts, phase_res=phase_res)
    raw = read_measured_surface(tmp_path / "m.dat")
    wavelength = float(np.float32(632.8e-9))
    expected = counts * 0.5 * wavelength / factor
    expected = np.where(counts >= 2147483640, np.nan, expected)
    np.testing.assert_allclose(raw.heights_m, expected, rtol=1e-6, equal_nan=True)
    assert raw.pixel_size_m == pytest.approx(0.5e-3, rel=1e-6)


def test_csv_grid_and_npy_in_metres(tmp_path: Path) -> None:
    heights = _map() * 1e-7
    np.savetxt(tmp_path / "m.csv", heights, delimiter=",")
    np.save(tmp_path / "m.npy", heights)
    for name in ("m.csv", "m.npy"):
        raw = read_measured_surface(tmp_path / name)
        np.testing.assert_allclose(raw.heights_m, heights, rtol=1e-12)
        assert raw.pixel_size_m is None and raw.file_units == "m"


def test_lengths_with_units() -> None:
    assert parse_length_m(b"0.391 mm", source="f", key="k") == pytest.approx(0.391e-3)
    assert parse_length_m("632.8 nm", source="f", key="k") == pytest.approx(632.8e-9)
    with pytest.raises(MeasuredSurfaceError, match=r"f: xpix = '0.4 furlong'"):
        parse_length_m("0.4 furlong", source="f", key="xpix")


def test_bad_files(tmp_path: Path) -> None:
    with pytest.raises(MeasuredSurfaceError, match=r"unknown format '\.tiff'"):
        read_measured_surface(tmp_path / "m.tiff")
    with pytest.raises(MeasuredSurfaceError, match="no such file"):
        read_measured_surface(tmp_path / "missing.h5")
    write_4d_h5(tmp_path / "nan.h5", np.full((4, 4), np.nan))
    with pytest.raises(MeasuredSurfaceError, match=r"nan\.h5: measurement0/genraw/data: all 16"):
        read_measured_surface(tmp_path / "nan.h5")
    write_4d_h5(tmp_path / "units.h5", _map(), height_units=b"furlongs")
    with pytest.raises(MeasuredSurfaceError, match="height_units = 'furlongs'"):
        read_measured_surface(tmp_path / "units.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(MeasuredSurfaceError, match=r"text\.h5: not a readable HDF5 file"):
        read_measured_surface(tmp_path / "text.h5")
    (tmp_path / "text.dat").write_bytes(b"\x00\x01\x02\x03rest")
    with pytest.raises(MeasuredSurfaceError, match=r"magic number 0x00010203"):
        read_measured_surface(tmp_path / "text.dat")
    write_zygo_datx(tmp_path / "u.datx", _map(), unit="Furlongs")
    with pytest.raises(MeasuredSurfaceError, match="Unit = 'Furlongs'"):
        read_measured_surface(tmp_path / "u.datx")
    np.save(tmp_path / "line.npy", np.zeros(5))
    with pytest.raises(MeasuredSurfaceError, match=r"line\.npy: array has shape \(5,\)"):
        read_measured_surface(tmp_path / "line.npy")


def test_our_datx_reader_agrees_with_prysms(tmp_path: Path) -> None:
    from prysm.io import read_zygo_datx as prysm_datx

    for unit, heights in (("NanoMeters", _map() * 40), ("Fringes", _map())):
        heights[3, 4] = np.nan
        write_zygo_datx(tmp_path / f"{unit}.datx", heights, unit=unit)
        ours = read_measured_surface(tmp_path / f"{unit}.datx").heights_m
        theirs = prysm_datx(tmp_path / f"{unit}.datx")["phase"] * 1e-9
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, equal_nan=True)


def _h5(path: Path, data: object, **attrs: object) -> Path:
    """A 4Sight-shaped file with `data` (None: a group) and the example's attributes."""
    import h5py

    defaults = {"height_units": b"wv", "wavelength": b"632.8 nm", "xpix": b"0.391 mm"}
    with h5py.File(path, "w") as f:
        group = f.create_group("measurement0/genraw")
        for key, value in {**defaults, **attrs}.items():
            group.attrs[key] = value
        if data is None:
            group.create_group("data")
        else:
            group.create_dataset("data", data=data, compression="gzip")
    return path


def test_4d_files_with_wrong_contents_are_named(tmp_path: Path) -> None:
    # Each was an internal error, a vague "could not convert string to float", or accepted.
    cases = [
        (None, {}, r"measurement0/genraw/data is a group, not a dataset"),
        (np.array([[b"a", b"b"], [b"c", b"d"]]), {}, r"holds \|S1: must hold real numbers"),
        (np.ones((4, 4), complex), {}, r"holds complex128: must hold real numbers"),
        (np.ones((4, 4), bool), {}, r"holds bool: must hold real numbers"),
        (np.zeros((4, 4), dtype=[("a", "f4")]), {}, r"must hold real numbers"),
        (_map(), {"wavelength": b"0 nm"}, r"wavelength = 0\.0 m: must be a wavelength in "),
        (_map(), {"wavelength": b"-632.8 nm"}, r"wavelength = -6\.328e-07 m: must be a wave"),
        (_map(), {"aspect": b"square"}, r"aspect = 'square': must be a number in \(0, 10\]"),
        (_map(), {"aspect": np.float32(np.nan)}, r"aspect = 'nan': must be a number in"),
    ]
    for k, (data, attrs, message) in enumerate(cases):
        path = _h5(tmp_path / f"m{k}.h5", data, **attrs)
        with pytest.raises(MeasuredSurfaceError, match=message):
            read_measured_surface(path)


def test_a_compressed_map_too_big_to_read_is_refused_before_reading(tmp_path: Path) -> None:
    from process.resources import use_memory_budget

    path = _h5(tmp_path / "big.h5", np.zeros((4000, 1000), np.float32))
    assert path.stat().st_size < 2**20  # the file's size says nothing of its 4 M pixels
    with (
        use_memory_budget(300 * 2**20),
        pytest.raises(
            MeasuredSurfaceError,
            match=r"a map of 4,000,000 pixels would need at least .*--max-memory",
        ),
    ):
        read_measured_surface(path)
    with use_memory_budget(2**31):
        assert read_measured_surface(path).heights_m.shape == (4000, 1000)


def test_datx_and_dat_headers_with_wrong_values_are_named(tmp_path: Path) -> None:
    import h5py

    def datx(name: str, attribute: str, value: object, unit: str = "Fringes") -> Path:
        path = tmp_path / name
        write_zygo_datx(path, _map(), unit=unit)
        with h5py.File(path, "a") as f:
            surface = f["Data/Surface"]
            surface[next(iter(surface))].attrs[attribute] = value
        return path

    with pytest.raises(MeasuredSurfaceError, match=r"No Data = np\.bytes_\(b'none'\): must be a"):
        read_measured_surface(datx("a.datx", "No Data", np.bytes_(b"none"), "NanoMeters"))
    with pytest.raises(MeasuredSurfaceError, match=r"Wavelength = -6\.328e-07 m: must be a wave"):
        read_measured_surface(datx("b.datx", "Wavelength", np.array([-632.8e-9])))
    with pytest.raises(MeasuredSurfaceError, match=r"Obliquity Factor = array\(\[0\.\]\): must"):
        read_measured_surface(datx("c.datx", "Obliquity Factor", np.array([0.0])))
    # A converter of another shape is no calibration (was IndexError, an internal error).
    raw = read_measured_surface(datx("d.datx", "X Converter", np.float64(3.0), "NanoMeters"))
    assert raw.pixel_size_m is None
    write_metropro_dat(tmp_path / "z.dat", np.zeros((4, 5), int), wavelength_m=0.0)
    with pytest.raises(MeasuredSurfaceError, match=r"header wavelength = 0\.0 m: must be a wave"):
        read_measured_surface(tmp_path / "z.dat")
    np.save(tmp_path / "c.npy", np.ones((4, 4), complex))
    with pytest.raises(MeasuredSurfaceError, match=r"array of complex128: must hold real numbers"):
        read_measured_surface(tmp_path / "c.npy")
