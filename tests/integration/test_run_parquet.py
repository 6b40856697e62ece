"""A job over `[output] csv_max_rows`: trajectory.parquet and force.parquet, checked back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from process.cli import main as polishplan
from process.force_csv import FORCE_COLUMNS, read_force_csv, write_force_csv
from process.job import load_job
from process.job_run import JobResult, run_job
from process.trajectory_csv import TRAJECTORY_COLUMNS, read_trajectory_csv, write_trajectory_csv

ROOT = Path(__file__).parents[2]
MAX_ROWS = 20_000  # the plate job has ~91 000 servo samples
TRAJECTORY_DECIMALS = [4, None, 7, 7, 7, 7, 8, 8, 8, 6, 8, 8, 7, 8, 8, 7, 7, 7, 7, 7]
FORCE_DECIMALS = [4, 6, 4, 5, 8, 5, 2, 2, 8, 8]


@pytest.fixture(scope="module")
def long_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, JobResult]:
    folder = tmp_path_factory.mktemp("parquet")
    job = folder / "job.toml"
    job.write_text(
        (ROOT / "examples" / "aluminium_plate.toml").read_text()
        + f"\n[output]\ncsv_max_rows = {MAX_ROWS}\n"
    )
    out = folder / "out"
    result = run_job(load_job(job), out)
    return out, result


def _assert_as_the_csv(parquet: dict, csv: dict, names, decimals) -> None:
    for name, d in zip(names, decimals, strict=True):
        if d is None:  # text: the same labels row by row
            assert parquet[name].tolist() == csv[name].tolist(), name
            continue
        # The CSV prints d decimals (half a unit of rounding); Parquet keeps the float64.
        np.testing.assert_allclose(
            parquet[name], csv[name], rtol=0, atol=0.5 * 10.0**-d * (1 + 1e-9), err_msg=name
        )


def test_long_tables_are_parquet_with_the_csv_columns_and_values(
    long_run: tuple[Path, JobResult], tmp_path: Path
) -> None:
    import pyarrow.parquet as pq

    out, result = long_run
    names = {p.name for p in out.iterdir()}
    assert {"trajectory.parquet", "force.parquet"} <= names
    assert not names & {"trajectory.csv", "force.csv"}
    rows = result.plan.trajectory.t_s.size
    assert rows > MAX_ROWS
    trajectory_file = pq.ParquetFile(out / "trajectory.parquet")
    assert trajectory_file.schema_arrow.names == list(TRAJECTORY_COLUMNS)
    assert trajectory_file.metadata.num_rows == rows
    assert trajectory_file.metadata.num_row_groups > 1  # streamed, not one table
    assert pq.read_schema(out / "force.parquet").names == list(FORCE_COLUMNS)
    # What the run would have written as CSV, from the same trajectory and trace.
    trajectory = result.plan.trajectory
    # The default plate sits at the world origin, unturned: (u, v) = (x, y).
    expected = write_trajectory_csv(
        tmp_path / "trajectory.csv", trajectory, trajectory.tip_position_m[:, :2]
    )
    assert expected.name == "trajectory.csv"
    _assert_as_the_csv(
        read_trajectory_csv(out / "trajectory.parquet"),
        read_trajectory_csv(expected),
        TRAJECTORY_COLUMNS,
        TRAJECTORY_DECIMALS,
    )
    force_csv = write_force_csv(
        tmp_path / "force.csv", result.trace, result.plan.trajectory.s_m, csv_max_rows=rows
    )
    _assert_as_the_csv(
        read_force_csv(out / "force.parquet"),
        read_force_csv(force_csv),
        FORCE_COLUMNS,
        FORCE_DECIMALS,
    )


def test_check_program_reads_the_parquet_tables(
    long_run: tuple[Path, JobResult], capsys: pytest.CaptureFixture[str]
) -> None:
    out, _ = long_run
    assert polishplan(["check-program", str(out / "program.pmc")]) == 0
    text = capsys.readouterr().out
    assert "tip deviation from the plan" in text and "warning" not in text
    report = json.loads((out / "report.json").read_text())["program"]
    assert report["max_tip_deviation_m"] <= 2e-5
    # The tables are really read: a tolerance below the export's deviation fails on the path.
    assert polishplan(["check-program", str(out / "program.pmc"), "--tolerance", "1e-6"]) == 1


@pytest.mark.parametrize("table", ["trajectory", "force"])
@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_a_damaged_parquet_table_beside_a_program_is_exit_2(
    long_run: tuple[Path, JobResult],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    table: str,
    damage: str,
) -> None:
    out, _ = long_run
    for name in ("program.pmc", "trajectory.parquet", "force.parquet"):
        (tmp_path / name).write_bytes((out / name).read_bytes())
    data = (out / f"{table}.parquet").read_bytes()
    damaged = data[: len(data) // 2] if damage == "truncated" else data[:4] + b"\x00" * 4096
    (tmp_path / f"{table}.parquet").write_bytes(damaged)
    capsys.readouterr()
    assert polishplan(["check-program", str(tmp_path / "program.pmc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert f"{table}.parquet: not a readable Parquet table" in err[0]
