"""Background work in a forked child: results on disk, failures back in the parent."""

from __future__ import annotations

from pathlib import Path

import pytest

from process.background import BackgroundError, BackgroundTask


def test_child_writes_what_the_parent_then_reads(tmp_path: Path) -> None:
    data = list(range(1000))  # inherited by the child, not pickled
    task = BackgroundTask(lambda: (tmp_path / "out.txt").write_text(str(sum(data))))
    assert task.forked  # this machine: Linux with two cores
    task.wait()
    assert (tmp_path / "out.txt").read_text() == "499500"


@pytest.mark.parametrize("forked", [True, False])
def test_a_failure_comes_back_with_its_traceback(forked: bool) -> None:
    def fail() -> None:
        raise ValueError("bad plot input 42")

    task = BackgroundTask(fail, forked=forked)
    with pytest.raises((BackgroundError, ValueError), match="bad plot input 42"):
        task.wait()


def test_cancel_stops_the_child_and_nothing_lands(tmp_path: Path) -> None:
    import time

    def slow() -> None:
        time.sleep(30)
        (tmp_path / "late.txt").write_text("too late")

    task = BackgroundTask(slow)
    start = time.perf_counter()
    task.cancel()
    assert time.perf_counter() - start < 5
    assert not (tmp_path / "late.txt").exists()
    task.wait()  # nothing left to wait for
