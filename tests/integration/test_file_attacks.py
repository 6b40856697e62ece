"""Hostile input files through the CLI (session 10's attack on every file input).

Each test is one attack that once ended in a traceback-free but wrong answer: an internal
error, a vague message, a multi-line message, a silent acceptance. Every refusal is exit 2,
one line naming the file or key and what is allowed, and nothing written.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from process.cli import main as polishplan

ROOT = Path(__file__).resolve().parents[2]
PLATE = (ROOT / "examples" / "aluminium_plate.toml").read_text()
FIGURING = (ROOT / "examples" / "figuring_plate.toml").read_text()


def _refused(capsys: pytest.CaptureFixture[str], tmp_path: Path, job: Path, *words: str) -> str:
    """Run `polishplan run job`: exit 2, one line holding `words`, no output folder."""
    out = tmp_path / "out"
    code = polishplan(["run", str(job), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    for word in words:
        assert word in err[0], err
    assert not out.exists()
    return err[0]


def _figuring_job(tmp_path: Path, map_name: str, extra: str = "") -> Path:
    text = FIGURING.replace("measured_4d_sample.h5", map_name)
    text = re.sub(
        r"(?m)^clear_aperture_radius_m = 0\.180.*$", "clear_aperture_radius_m = 0.03", text
    )
    text = text.replace("[figuring]\n", f"[figuring]\n{extra}\n")
    path = tmp_path / "job.toml"
    path.write_text(text)
    return path


def test_a_feed_of_a_denormal_is_refused_for_its_size_not_a_crash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 1.6 m at 5e-324 m/s: an infinite duration (was OverflowError, "internal error", exit 1).
    job = tmp_path / "job.toml"
    job.write_text(PLATE.replace("feed_m_s = 0.020", "feed_m_s = 5e-324"))
    _refused(capsys, tmp_path, job, "planner.feed_m_s", "of memory")


def test_a_ragged_csv_map_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # numpy's message spans two lines ("Some errors were detected !\n    Line #2 ...").
    (tmp_path / "m.csv").write_text("1e-9,2e-9,3e-9\n1e-9,2e-9\n1e-9,2e-9,3e-9\n")
    job = _figuring_job(tmp_path, "m.csv", "pixel_size_m = 0.05")
    _refused(capsys, tmp_path, job, "m.csv", "not a CSV grid of numbers", "Line #2")


SCENARIO = (ROOT / "examples" / "force" / "step_10_30.toml").read_text()


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "t_s = 3.0",
            "t_s = 300.0",
            r"steps\[0\]\.t_s = 300\.0: its window .* \[0, 5\.998\] \[s\]",
        ),
        ("to_N = 30.0", "to_N = 10.0", r"steps\[0\]: from_N = to_N = 10\.0: must differ"),
        ("duration_s = 6.0", "duration_s = 5e-324", r"scenario\.duration_s = 5e-324: shorter"),
    ],
)
def test_a_scenario_whose_figures_cannot_exist_is_refused_before_it_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, message: str
) -> None:
    # Each ran the whole simulation, then failed on numpy's "zero-size array" or "no samples in
    # the window [300.0, inf) s": exit 2 without a key.
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace(old, new, 1))
    out = tmp_path / "out"
    code = polishplan(["force", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert re.search(message, err[0]) and err[0].startswith("polishplan force: error: "), err
    assert str(path) in err[0] and not out.exists()


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_an_empty_job_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str
) -> None:
    # A job file truncated to nothing ran the whole default job and exited 0.
    job = tmp_path / "job.toml"
    job.write_text(text)
    _refused(capsys, tmp_path, job, "job.toml: empty (no table, no key)")


def test_control_characters_in_a_name_do_not_reach_the_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A job named "a ESC[31m b" recoloured the terminal that ran it.
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.replace('name = "step_10_30"', 'name = "a\\u001b[31mb\\rc"'))
    assert polishplan(["force", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\r" not in out
    assert "a\\x1b[31mb\\x0dc" in out
