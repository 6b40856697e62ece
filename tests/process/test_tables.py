"""CSV tables: the fast fixed-point writer against Python's own formatting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from process import tables
from process.tables import (
    LabelColumn,
    TableError,
    read_csv_columns,
    read_table,
    read_table_columns,
    table_name,
    write_csv_columns,
    write_parquet_columns,
    write_table,
)


def _python_text(columns, formats) -> list[str]:
    rows = []
    for values in zip(*columns, strict=True):
        cells = []
        for value, fmt in zip(values, formats, strict=True):
            if fmt == "s":
                cells.append(str(value))
            elif np.isnan(value):
                cells.append("")
            else:
                cells.append(fmt % value)
        rows.append(",".join(cells))
    return rows


@pytest.mark.parametrize("decimals", [0, 1, 2, 4, 6, 7, 8, 10])
def test_fixed_point_cells_are_pythons_digits(tmp_path: Path, decimals: int) -> None:
    rng = np.random.default_rng(decimals)
    n = 20_000
    values = rng.normal(size=n) * 10.0 ** rng.integers(-4, 4, n)
    values[:6] = [0.0, -0.0, -1e-12, 0.5, 2.5, -2.5]  # signs of zero, halves
    fmt = f"%.{decimals}f"
    write_csv_columns(tmp_path / "t.csv", ["x"], [values], [fmt])
    written = (tmp_path / "t.csv").read_text().split("\n")[1:-1]
    expected = _python_text([values], [fmt])
    # Same digits, except where x 10^N sits within a rounding error of a half: one unit in
    # the last place, and only there.
    differ = [i for i, (a, b) in enumerate(zip(written, expected, strict=True)) if a != b]
    assert len(differ) <= 2
    for i in differ:
        scaled = abs(values[i]) * 10.0**decimals
        assert abs(scaled - np.floor(scaled) - 0.5) < 1e-6
        assert abs(float(written[i]) - float(expected[i])) <= 1.01 * 10.0**-decimals


def test_special_values_labels_and_the_header(tmp_path: Path) -> None:
    labels = np.array(["approach", "polish", "polish", "retract", "approach"])
    x = np.array([1.25, np.nan, -0.0, np.inf, -np.inf])
    y = np.array([3.0, 4.0, 5.0, 6.0, 7.0])
    write_csv_columns(
        tmp_path / "t.csv", ["segment", "x", "y"], [labels, x, y], ["s", "%.2f", "%.0f"]
    )
    assert (tmp_path / "t.csv").read_text() == (
        "segment,x,y\napproach,1.25,3\npolish,,4\npolish,-0.00,5\nretract,inf,6\napproach,-inf,7\n"
    )
    back = read_csv_columns(tmp_path / "t.csv")
    assert back["segment"].tolist() == labels.tolist()
    np.testing.assert_array_equal(back["y"], y)


def test_other_formats_and_huge_values_take_the_python_path(tmp_path: Path) -> None:
    depth = np.array([1.234567e-9, np.nan, 5e-7])
    big = np.array([1e17, 2.0, 3.0])  # 1e17 x 10^2 is beyond 2^53: no integer digits
    write_csv_columns(tmp_path / "t.csv", ["d", "b"], [depth, big], ["%.6e", "%.2f"])
    assert (tmp_path / "t.csv").read_text().split("\n")[1:-1] == _python_text(
        [depth, big], ["%.6e", "%.2f"]
    )
    write_csv_columns(tmp_path / "u.csv", ["b"], [big], ["%.2f"])
    assert (tmp_path / "u.csv").read_text().split("\n")[1] == "100000000000000000.00"


def test_unequal_columns_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unequal length"):
        write_csv_columns(tmp_path / "t.csv", ["a", "b"], [np.zeros(2), np.zeros(3)], ["%.1f"] * 2)


def test_a_label_column_writes_what_its_strings_write(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    codes = rng.integers(0, 3, 5000).astype(np.int8)
    labels = ("approach", "polish", "retract")
    x = rng.normal(size=5000)
    strings = np.array(labels)[codes]
    for fmt in ("%.5f", "%.3e"):  # the fixed-point and the Python path
        write_csv_columns(
            tmp_path / "a.csv", ["s", "x"], [LabelColumn(codes, labels), x], ["s", fmt]
        )
        write_csv_columns(tmp_path / "b.csv", ["s", "x"], [strings, x], ["s", fmt])
        assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_the_python_path_streams_blocks_with_the_same_text(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    x = np.linspace(-1.0, 1.0, 1001)
    x[7] = np.nan
    write_csv_columns(tmp_path / "one.csv", ["x", "y"], [x, x**2], ["%.6e", "%.3e"])
    monkeypatch.setattr(tables, "BLOCK_ROWS", 64)
    write_csv_columns(tmp_path / "blocks.csv", ["x", "y"], [x, x**2], ["%.6e", "%.3e"])
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "blocks.csv").read_bytes()
    assert (tmp_path / "one.csv").read_text().count("\n") == 1002
    lines = (tmp_path / "one.csv").read_text().split("\n")
    assert lines[8] == "," and lines[9] == "-9.840000e-01,9.683e-01"  # NaN: empty cells


def test_parquet_beyond_csv_max_rows_in_row_groups(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pyarrow.parquet as pq

    monkeypatch.setattr(tables, "BLOCK_ROWS", 100)
    rng = np.random.default_rng(5)
    n = 1050
    codes = rng.integers(0, 2, n)
    x = rng.normal(size=n)
    x[3] = np.nan
    names, formats = ("t_s", "segment", "x_m"), ("%.3f", "s", "%.6f")
    columns = [np.arange(n) * 1e-3, LabelColumn(codes, ("a", "b")), x]
    assert table_name("t", n, n) == "t.csv" and table_name("t", n, n - 1) == "t.parquet"
    assert write_table(tmp_path / "t.csv", names, columns, formats, csv_max_rows=n).name == "t.csv"
    written = write_table(tmp_path / "t.csv", names, columns, formats, csv_max_rows=n - 1)
    assert written == tmp_path / "t.parquet"
    meta = pq.ParquetFile(written).metadata
    assert (meta.num_rows, meta.num_row_groups) == (n, 11)
    back = read_table(written)
    assert list(back) == list(names)
    np.testing.assert_array_equal(back["x_m"], x)  # full float64, NaN kept
    assert back["segment"].tolist() == np.array(["a", "b"])[codes].tolist()
    csv = read_csv_columns(tmp_path / "t.csv")
    np.testing.assert_allclose(back["t_s"], csv["t_s"], atol=5e-4)
    assert read_table_columns(written, ["x_m"]).keys() == {"x_m"}
    with pytest.raises(TableError, match="no column 'y_m'"):
        read_table_columns(written, ["y_m"])
    # Plain string columns (not labels) become Parquet text too; an empty table has the schema.
    write_parquet_columns(tmp_path / "s.parquet", ["s"], [np.array(["x", "y"])], text=[True])
    assert read_table(tmp_path / "s.parquet")["s"].tolist() == ["x", "y"]
    write_parquet_columns(tmp_path / "e.parquet", ["a"], [np.zeros(0)])
    assert read_table(tmp_path / "e.parquet")["a"].size == 0


def test_a_damaged_parquet_table_is_a_table_error(tmp_path: Path) -> None:
    write_parquet_columns(tmp_path / "t.parquet", ["a"], [np.arange(5000.0)])
    data = (tmp_path / "t.parquet").read_bytes()
    (tmp_path / "t.parquet").write_bytes(data[: len(data) - 100])
    with pytest.raises(TableError, match="not a readable Parquet table"):
        read_table(tmp_path / "t.parquet")
    with pytest.raises(TableError, match="not a readable Parquet table"):
        read_table_columns(tmp_path / "t.parquet", ["a"])
