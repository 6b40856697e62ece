"""CSV tables: the fast fixed-point writer against Python's own formatting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from process.tables import read_csv_columns, write_csv_columns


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
