"""A failed run leaves the output folder as it was."""

from __future__ import annotations

from pathlib import Path

import pytest

from process.exceptions import OutputError
from process.staged_output import StagedOutput


def test_files_land_together_on_success(tmp_path: Path) -> None:
    with StagedOutput(tmp_path) as out:
        out.write_text("a.txt", "A")
        out.write_json("b.json", {"x": 1})
        assert not (tmp_path / "a.txt").exists()  # not before the end
    assert (tmp_path / "a.txt").read_text() == "A"
    assert (tmp_path / "b.json").read_text().strip() == '{\n  "x": 1\n}'
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_failure_leaves_old_files_and_no_new_ones(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(RuntimeError), StagedOutput(tmp_path) as out:
        out.write_text("a.txt", "new")
        out.write_text("c.txt", "half")
        raise RuntimeError("the run failed")
    assert (tmp_path / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_a_file_announced_but_never_written_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="never written"), StagedOutput(tmp_path) as out:
        out.path("missing.csv")
    assert list(tmp_path.iterdir()) == []
