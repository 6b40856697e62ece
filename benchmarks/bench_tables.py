"""Long servo-rate tables: time and memory of writing trajectory-shaped tables.

Each case runs in its own process (a clean peak RSS): the table's columns are made first, then
written; "added" is the peak resident memory the writing added over the columns themselves.
Side by side: the streamed CSV writer, the streamed Parquet writer (`process.tables`, what a
job beyond `[output] csv_max_rows` writes), and one whole `pyarrow.table` written at once with
the segment column expanded to strings (what streaming avoids).

    python benchmarks/bench_tables.py            # 2 million rows
    ROWS=10000000 python benchmarks/bench_tables.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROWS = int(os.environ.get("ROWS", 2_000_000))
SEGMENTS = ("approach", "polish", "retract")


def _columns(n: int) -> tuple[list, list[str], list[str]]:
    from process.tables import LabelColumn
    from process.trajectory_csv import TRAJECTORY_COLUMNS

    rng = np.random.default_rng(0)
    numeric = [np.cumsum(rng.normal(size=n)) * 1e-4 for _ in range(len(TRAJECTORY_COLUMNS) - 1)]
    codes = np.repeat(np.array([0, 1, 2], dtype=np.int8), [n // 10, n - 2 * (n // 10), n // 10])
    columns = [numeric[0], LabelColumn(codes, SEGMENTS), *numeric[1:]]
    formats = ["%.4f", "s"] + ["%.7f"] * (len(TRAJECTORY_COLUMNS) - 2)
    return columns, list(TRAJECTORY_COLUMNS), formats


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _case(kind: str, n: int, folder: Path) -> None:
    import pyarrow  # noqa: F401  (imported before the baseline: its own memory is not the table's)
    import pyarrow.parquet as pq

    from process.tables import write_csv_columns, write_parquet_columns

    columns, names, formats = _columns(n)
    base = _peak_mib()
    clock = time.perf_counter()
    if kind == "csv":
        path = folder / "t.csv"
        write_csv_columns(path, names, columns, formats)
    elif kind == "parquet":
        path = folder / "t.parquet"
        write_parquet_columns(path, names, columns)
    else:  # one whole table, the labels expanded
        path = folder / "whole.parquet"
        import pyarrow as pa

        data = {
            name: (column.strings() if hasattr(column, "labels") else column)
            for name, column in zip(names, columns, strict=True)
        }
        pq.write_table(pa.table(data), path, compression="zstd")
    seconds = time.perf_counter() - clock
    print(
        f"{kind:>14}: {seconds:6.2f} s, {path.stat().st_size / 2**20:7.1f} MiB on disk, "
        f"+{_peak_mib() - base:7.1f} MiB peak memory while writing",
        flush=True,
    )


def main() -> None:
    if len(sys.argv) == 3:
        with tempfile.TemporaryDirectory() as folder:
            _case(sys.argv[1], int(sys.argv[2]), Path(folder))
        return
    print(
        f"{ROWS:,} rows x 18 columns (trajectory.csv's); the columns alone "
        f"{ROWS * 17 * 8 / 2**20:.0f} MiB + 1 B a row of segment codes"
    )
    for kind in ("csv", "parquet", "whole"):
        subprocess.run([sys.executable, __file__, kind, str(ROWS)], check=True)


if __name__ == "__main__":
    main()
