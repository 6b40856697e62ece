"""CSV tables written column-wise (fast enough for 10^5 rows), and read back."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["read_csv_columns", "write_csv_columns"]


def write_csv_columns(
    path: str | Path, names: Sequence[str], columns: Sequence[np.ndarray], formats: Sequence[str]
) -> None:
    """Write equally long columns; a format is a %-format or "s" for strings; NaN -> empty."""
    converted: list[list[Any]] = []
    for column, fmt in zip(columns, formats, strict=True):
        if fmt == "s":
            converted.append(np.asarray(column, dtype=str).tolist())
        else:
            converted.append(np.asarray(column, dtype=float).tolist())
    row = ",".join("%s" if fmt == "s" else fmt for fmt in formats)
    lines = [row % values for values in zip(*converted, strict=True)]
    text = "\n".join(lines)
    if "nan" in text:  # rare: empty cells for missing values (e.g. s_m without a path)
        text = "\n".join(
            ",".join("" if c == "nan" else c for c in line.split(",")) for line in lines
        )
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(",".join(names) + "\n")
        stream.write(text)
        stream.write("\n")


def read_csv_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV written by `write_csv_columns`: numeric columns as floats, others as str."""
    with open(path, encoding="utf-8") as stream:
        names = stream.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in stream if line.strip()]
    table = list(zip(*rows, strict=True)) if rows else [[] for _ in names]
    out: dict[str, np.ndarray] = {}
    for name, column in zip(names, table, strict=True):
        try:
            out[name] = np.array([float(x) if x else np.nan for x in column])
        except ValueError:
            out[name] = np.array(column)
    return out
