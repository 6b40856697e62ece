"""figuring.png, dwell.csv, residual.csv, CSV-or-Parquet tables, the report's figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from process.figuring.dwell_solver import solve_dwell
from process.figuring.outputs import (
    plot_figuring,
    write_dwell_csv,
    write_residual_csv,
    write_table,
)
from process.figuring.prediction import predict_from_dwell
from process.figuring.report import build_figuring_report
from process.figuring.surface_map import PlacedSurface
from process.figuring.tif import compute_preston_tif
from process.removal import PlanetaryHead
from process.report import to_plain
from process.tables import read_csv_columns

STEP = 2e-3
TIF = compute_preston_tif(PlanetaryHead.from_rpm(0.02, 60.0, 300.0, 0.01), 1e-13, STEP)


@pytest.fixture(scope="module")
def solved():
    surface = PlacedSurface.on_disc(
        lambda u, v: 2e-8 * (u**2 - v**2) / 0.03**2,
        radius_m=0.03,
        half_width_m=0.03 + TIF.radius_m + 2 * STEP,
        step_m=STEP,
        removed_terms={"piston": 1e-9},
        file_format="npy",
        source="x.npy",
    )
    solution = solve_dwell(surface, TIF, force_N=10.0, min_dwell_s_per_m2=4000.0)
    return surface, solution, predict_from_dwell(surface, solution)


def test_dwell_and_residual_csv(tmp_path: Path, solved) -> None:
    surface, solution, prediction = solved
    write_dwell_csv(tmp_path / "dwell.csv", solution)
    write_residual_csv(tmp_path / "residual.csv", prediction)
    dwell = read_csv_columns(tmp_path / "dwell.csv")
    assert list(dwell) == ["u_m", "v_m", "dwell_s_per_m2"]
    assert dwell["u_m"].size == int(solution.region.sum())
    np.testing.assert_allclose(
        np.sum(dwell["dwell_s_per_m2"]) * STEP**2, solution.process_time_s, rtol=1e-5
    )
    residual = read_csv_columns(tmp_path / "residual.csv")
    assert list(residual) == ["u_m", "v_m", "initial_m", "removal_m", "residual_m"]
    assert residual["u_m"].size == int(surface.aperture.sum())
    assert np.all(np.hypot(residual["u_m"], residual["v_m"]) <= 0.03 + 1e-9)
    rms = np.sqrt(np.mean(residual["residual_m"] ** 2))
    assert rms == pytest.approx(prediction.residual_rms_m, rel=1e-4)


def test_tables_become_parquet_beyond_csv_max_rows(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    t = np.arange(10) * 1e-3
    columns = [t, np.sin(t)]
    small = write_table(tmp_path / "a", ("t_s", "x_m"), columns, ("%.3f", "%.6f"), csv_max_rows=10)
    assert small.name == "a.csv" and read_csv_columns(small)["t_s"].size == 10
    big = write_table(tmp_path / "b", ("t_s", "x_m"), columns, ("%.3f", "%.6f"), csv_max_rows=9)
    assert big.name == "b.parquet"
    table = pq.read_table(big)
    assert table.column_names == ["t_s", "x_m"]
    np.testing.assert_array_equal(table.column("x_m").to_numpy(), np.sin(t))


def test_figuring_png_and_report(tmp_path: Path, solved) -> None:
    surface, solution, prediction = solved
    plot_figuring(tmp_path / "figuring.png", prediction, solution, title="test")
    with Image.open(tmp_path / "figuring.png") as image:
        assert image.size == (1500, 520)
        assert len(np.unique(np.asarray(image.convert("RGB")).reshape(-1, 3), axis=0)) > 100
    report = build_figuring_report(
        surface,
        solution,
        prediction,
        clear_aperture_radius_m=0.03,
        pitch_m=STEP,
        tif_source="preston",
    )
    text = json.dumps(to_plain(report), allow_nan=False)
    back = json.loads(text)
    assert back["residual_rms_m"] == prediction.residual_rms_m
    assert back["removed_terms"] == {"piston": 1e-9}
    assert back["residual_rms_m"] < 0.2 * back["initial_rms_m"]
