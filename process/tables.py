"""Tables written column-wise (CSV, or Parquet beyond `csv_max_rows` rows), and read back.

The servo-rate tables are long (50 000 rows per metre of path at 1 kHz and 20 mm/s; a
figuring job of hours has 10^7), and CPython formats a float in ~0.4 us: 1.6 million numbers
of the default job's trajectory.csv would take 0.65 s. Columns in fixed-point formats ("%.Nf")
are therefore formatted by `fixed_point.format_rows` (~25 ns a number); any other format (e.g.
"%.6e") takes the plain Python path. Both stream blocks of `BLOCK_ROWS` rows to the file, so
no table is ever held as one string.

`write_table` writes `<name>.csv`, or `<name>.parquet` (the same column names, full float64
values, zstd) when the table has more rows than `csv_max_rows`; the Parquet file is streamed
in row groups of `BLOCK_ROWS` rows with `pyarrow.parquet.ParquetWriter`. A text column may be
a `LabelColumn` (codes into a few labels: the trajectory's segment), which is never expanded
into one string per row (a `<U8` array of 10^7 rows would be 320 MB).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from process.fixed_point import format_rows, pack_prefixes

__all__ = [
    "CSV_MAX_ROWS",
    "LabelColumn",
    "TableError",
    "csv_field",
    "read_csv_columns",
    "read_table",
    "read_table_columns",
    "table_name",
    "write_csv_columns",
    "write_parquet_columns",
    "write_table",
]

BLOCK_ROWS = 1 << 16
"""Rows formatted per block (the block's text is written before the next one is made), and
rows per Parquet row group."""
CSV_MAX_ROWS = 1_000_000
"""Default `[output] csv_max_rows`: longer tables are written as Parquet."""
TABLE_SUFFIXES = (".csv", ".parquet")


class TableError(ValueError):
    """A table that cannot be read: not Parquet, truncated, a column missing (bad input)."""


@dataclass(frozen=True)
class LabelColumn:
    """A text column as codes into a few labels (row i holds `labels[codes[i]]`).

    Attributes:
        codes: Integer code per row.
        labels: The label of each code.
    """

    codes: np.ndarray
    labels: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.codes)

    def strings(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Rows [start, stop) as strings."""
        return np.asarray(self.labels)[np.asarray(self.codes[start:stop], dtype=np.intp)]


def table_name(stem: str, rows: int, csv_max_rows: int = CSV_MAX_ROWS) -> str:
    """`stem.csv`, or `stem.parquet` for a table of more than `csv_max_rows` rows."""
    return f"{stem}{TABLE_SUFFIXES[rows > csv_max_rows]}"


def write_table(
    path: str | Path,
    names: Sequence[str],
    columns: Sequence[Any],
    formats: Sequence[str],
    *,
    csv_max_rows: int = CSV_MAX_ROWS,
) -> Path:
    """`<path>.csv`, or `<path>.parquet` (same column names) beyond `csv_max_rows` rows.

    `path` may carry either suffix or none: the row count decides (`table_name`). Formats
    apply to the CSV ("s" marks a text column in both). Returns the path written.
    """
    rows = len(columns[0]) if columns else 0
    base = Path(path)
    stem = base.stem if base.suffix in TABLE_SUFFIXES else base.name
    target = base.with_name(table_name(stem, rows, csv_max_rows))
    if target.suffix == ".csv":
        write_csv_columns(target, names, columns, formats)
    else:
        write_parquet_columns(target, names, columns, text=[f == "s" for f in formats])
    return target


def write_parquet_columns(
    path: str | Path,
    names: Sequence[str],
    columns: Sequence[Any],
    *,
    text: Sequence[bool] | None = None,
) -> None:
    """Write equally long columns as Parquet, one row group of `BLOCK_ROWS` rows at a time.

    Numbers are float64 (NaN stays NaN); text columns (`text[j]`, or a `LabelColumn`) are
    dictionary-encoded strings.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    _check_lengths(columns)
    text = [False] * len(columns) if text is None else list(text)
    kinds = [isinstance(c, LabelColumn) or t for c, t in zip(columns, text, strict=True)]
    label = pa.dictionary(pa.int32(), pa.string())
    schema = pa.schema(
        [(n, label if k else pa.float64()) for n, k in zip(names, kinds, strict=True)]
    )
    n = len(columns[0]) if columns else 0
    # Dictionary pages only for the text columns: tried on float columns they made writing
    # 5x slower and the file 25 % larger (benchmarks/bench_tables.py).
    dictionary = [n for n, k in zip(names, kinds, strict=True) if k]
    with pq.ParquetWriter(path, schema, compression="zstd", use_dictionary=dictionary) as writer:
        for start in range(0, max(n, 1), BLOCK_ROWS):
            stop = min(start + BLOCK_ROWS, n)
            arrays = [
                _arrow_block(pa, column, is_text, start, stop)
                for column, is_text in zip(columns, kinds, strict=True)
            ]
            writer.write_table(pa.Table.from_arrays(arrays, schema=schema))


def _arrow_block(pa: Any, column: Any, is_text: bool, start: int, stop: int) -> Any:
    if isinstance(column, LabelColumn):
        return pa.DictionaryArray.from_arrays(
            pa.array(np.asarray(column.codes[start:stop], dtype=np.int32)),
            pa.array(list(column.labels), type=pa.string()),
        )
    if is_text:
        return pa.array(np.asarray(column[start:stop], dtype=str).tolist()).dictionary_encode()
    return pa.array(np.asarray(column[start:stop], dtype=np.float64))


def read_table_columns(path: str | Path, names: Sequence[str]) -> dict[str, np.ndarray]:
    """The named columns of a CSV or Parquet table (by its suffix).

    Raises:
        TableError: The file is not a readable table of that kind, or lacks a column.
    """
    path = Path(path)
    if path.suffix != ".parquet":
        table = read_csv_columns(path)
        missing = [n for n in names if n not in table]
        if missing:
            raise TableError(f"{path}: no column {missing[0]!r} (a table polishplan wrote?)")
        return {n: table[n] for n in names}
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        schema = pq.read_schema(path)
        missing = [n for n in names if n not in schema.names]
        if missing:
            raise TableError(f"{path}: no column {missing[0]!r} (a table polishplan wrote?)")
        table = pq.read_table(path, columns=list(names))
        return {n: _numpy(table.column(n)) for n in names}
    except (pa.ArrowException, OSError) as exc:
        raise TableError(
            f"{path}: not a readable Parquet table (truncated or corrupted?): {exc}"
        ) from None


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    """Every column of a CSV or Parquet table (by its suffix); text columns as str.

    Raises:
        TableError: A Parquet file that cannot be read.
    """
    path = Path(path)
    if path.suffix != ".parquet":
        return read_csv_columns(path)
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        names = pq.read_schema(path).names
    except (pa.ArrowException, OSError) as exc:
        raise TableError(f"{path}: not a readable Parquet table: {exc}") from None
    return read_table_columns(path, names)


def _numpy(column: Any) -> np.ndarray:
    import pyarrow as pa

    if pa.types.is_dictionary(column.type) or pa.types.is_string(column.type):
        return np.asarray(column.cast(pa.string()).to_pylist(), dtype=str)
    return column.to_numpy()


def _check_lengths(columns: Sequence[Any]) -> None:
    if len({len(c) for c in columns}) > 1:
        raise ValueError(f"columns of unequal length: {[len(c) for c in columns]}")


_FIXED = re.compile(r"%\.(\d{1,2})f")
_MAX_SCALED = 2.0**53  # |x| 10^N beyond this loses integer precision: plain Python path


def csv_field(text: str) -> str:
    """A text cell as RFC 4180 wants it, and never a formula.

    Quoted if it holds a comma, quote or line break; a cell starting with = + - @ or a tab is
    prefixed with ' (what spreadsheets do to show it as text).
    """
    if text[:1] in ("=", "+", "-", "@", "\t", "\r"):
        text = "'" + text
    if any(c in text for c in ',"\r\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def write_csv_columns(
    path: str | Path, names: Sequence[str], columns: Sequence[np.ndarray], formats: Sequence[str]
) -> None:
    """Write equally long columns; a format is a %-format or "s" for strings; NaN -> empty."""
    _check_lengths(columns)
    decimals = [_decimals(fmt) for fmt in formats]
    with open(path, "wb") as stream:
        stream.write((",".join(map(csv_field, names)) + "\n").encode("utf-8"))
        if all(d is not None for d in decimals) and _fits(columns, formats, decimals):
            _write_fixed(stream, columns, formats, decimals)
        else:
            _write_python(stream, columns, formats)


def _decimals(fmt: str) -> int | None:
    """Digits after the point of a "%.Nf" format, -1 for "s", None for any other format."""
    if fmt == "s":
        return -1
    match = _FIXED.fullmatch(fmt)
    return int(match.group(1)) if match else None


def _fits(columns: Sequence[np.ndarray], formats: Sequence[str], decimals: list[Any]) -> bool:
    for column, fmt, d in zip(columns, formats, decimals, strict=True):
        if fmt == "s" or len(column) == 0:
            continue
        values = np.asarray(column, dtype=float)
        finite = values[np.isfinite(values)]
        if finite.size and float(np.max(np.abs(finite))) * 10.0**d >= _MAX_SCALED:
            return False
    return True


def _write_fixed(
    stream: Any, columns: Sequence[np.ndarray], formats: Sequence[str], decimals: list[Any]
) -> None:
    n = len(columns[0]) if columns else 0
    labels: list[bytes] = []
    numeric = []
    for column, fmt in zip(columns, formats, strict=True):
        if isinstance(column, LabelColumn):
            numeric.append(np.asarray(column.codes, dtype=float) + len(labels))
            labels.extend(csv_field(name).encode("utf-8") for name in column.labels)
        elif fmt == "s":
            names, codes = np.unique(np.asarray(column, dtype=str), return_inverse=True)
            numeric.append(codes.astype(float) + len(labels))
            labels.extend(csv_field(name).encode("utf-8") for name in names)
        else:
            numeric.append(np.asarray(column, dtype=float))
    table = np.frombuffer(b"".join(labels), dtype=np.uint8) if labels else np.zeros(0, np.uint8)
    offsets = np.concatenate([[0], np.cumsum([len(b) for b in labels])]).astype(np.int64)
    digits = np.array(decimals, dtype=np.int64)
    prefixes = pack_prefixes([""] + [","] * (len(numeric) - 1))
    for start in range(0, n, BLOCK_ROWS):
        stop = min(start + BLOCK_ROWS, n)
        block = np.empty((stop - start, len(numeric)))
        for j, column in enumerate(numeric):
            block[:, j] = column[start:stop]
        stream.write(format_rows(block, digits, prefixes, table, offsets).tobytes())


def _write_python(stream: Any, columns: Sequence[Any], formats: Sequence[str]) -> None:
    n = len(columns[0]) if columns else 0
    row = ",".join("%s" if fmt == "s" else fmt for fmt in formats)
    for start in range(0, n, BLOCK_ROWS):
        stop = min(start + BLOCK_ROWS, n)
        converted: list[list[Any]] = []
        for column, fmt in zip(columns, formats, strict=True):
            if isinstance(column, LabelColumn):
                converted.append([csv_field(x) for x in column.strings(start, stop).tolist()])
            elif fmt == "s":
                block = np.asarray(column[start:stop], dtype=str)
                converted.append([csv_field(x) for x in block.tolist()])
            else:
                converted.append(np.asarray(column[start:stop], dtype=float).tolist())
        lines = [row % values for values in zip(*converted, strict=True)]
        text = "\n".join(lines)
        if "nan" in text:  # rare: empty cells for missing values (e.g. s_m without a path)
            text = "\n".join(
                ",".join("" if c == "nan" else c for c in line.split(",")) for line in lines
            )
        stream.write((text + "\n").encode("utf-8"))


def read_csv_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV written by `write_csv_columns`: numeric columns as floats, others as str."""
    with open(path, encoding="utf-8") as stream:
        names = stream.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in stream if line.strip()]
    table: list[Any] = list(zip(*rows, strict=True)) if rows else [[] for _ in names]
    out: dict[str, np.ndarray] = {}
    for name, column in zip(names, table, strict=True):
        try:
            out[name] = np.array([float(x) if x else np.nan for x in column])
        except ValueError:
            out[name] = np.array(column)
    return out
