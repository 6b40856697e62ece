"""`polishplan run` end to end: files, contracts, force along the path, bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from process.cli import main as polishplan
from process.force_csv import read_force_csv
from process.trajectory_csv import TRAJECTORY_COLUMNS, read_trajectory_csv

ROOT = Path(__file__).parents[2]
FILES = [
    "force.csv",
    "force.png",
    "preview.html",
    "program.pmc",
    "removal.csv",
    "removal.png",
    "report.json",
    "tif.csv",
    "trajectory.csv",
    "trajectory.png",
]


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("default")
    assert polishplan(["run", "--out", str(out)]) == 0
    return out


def test_default_job_writes_every_file(default_run: Path) -> None:
    assert sorted(p.name for p in default_run.iterdir()) == FILES
    header = (default_run / "trajectory.csv").read_text().split("\n", 1)[0]
    assert tuple(header.split(",")) == TRAJECTORY_COLUMNS
    report = json.loads((default_run / "report.json").read_text())
    assert report["checks"] == {
        "force_within_limit": True,
        "trajectory_within_limits": True,
        "program_within_tolerance": True,
    }
    assert report["removal"]["peak_depth_m"] > report["removal"]["mean_depth_along_path_m"] > 0
    assert report["program"]["max_tip_deviation_m"] < 2e-5
    assert report["planner"]["feed"]["fraction_within_1_percent"] == 1.0


def test_default_run_files_agree(default_run: Path) -> None:
    trajectory = read_trajectory_csv(default_run / "trajectory.csv")
    force = read_force_csv(default_run / "force.csv")
    np.testing.assert_allclose(trajectory["t_s"], force["t_s"])
    assert set(trajectory["segment"]) == {"approach", "polish", "retract"}
    polish = trajectory["segment"] == "polish"
    # On the plate, 10 N within +-1 N once loaded (the first 0.3 s load the pad).
    start = trajectory["t_s"][polish][0]
    loaded = polish & (force["t_s"] > start + 0.3)
    assert np.max(np.abs(force["f_contact_N"][loaded] - 10.0)) < 1.0
    assert np.all(force["f_desired_N"][~polish] == 0.0)


def test_default_program_checks_against_its_trajectory(default_run: Path) -> None:
    assert polishplan(["check-program", str(default_run / "program.pmc")]) == 0


@pytest.mark.xfail(
    strict=True,
    reason="issue 10: on the nonlinear cylinder (the job default) the force is 1.42 N off F_d "
    "outside the board/aluminium crossings (bound 1 N) and 2.70 N while crossing (bound 2 N; "
    "noise seeds 0-4: up to 1.42 / 2.70 N; session 13: 1.68 / 2.80 N): after a crossing onto "
    "the board the secant that scales the loop stays too stiff (the force sags by less than a "
    "re-measure's 2 N) and the force overshoots after the ramp; at a crossing's start the "
    "piston must follow y = F / k at F k' / k^2, ~10 mm/s (the table's 'stiffness ramp' rows)",
)
def test_force_with_height_error_and_board_aluminium_change(tmp_path: Path) -> None:
    job = ROOT / "examples" / "plate_board_aluminium.toml"
    assert polishplan(["run", str(job), "--out", str(tmp_path)]) == 0
    force = read_force_csv(tmp_path / "force.csv")
    t, f, f_d, k = (
        force["t_s"],
        force["f_contact_N"],
        force["f_desired_N"],
        force["k_e_true_N_per_m"],
    )
    polish = f_d > 0
    changing = np.zeros(t.size, dtype=bool)  # while the pad crosses a board/aluminium edge
    moving = np.flatnonzero(np.abs(np.diff(k)) > 0)
    for i in moving:
        changing |= np.abs(t - t[i]) < 0.1
    start = t[polish][0]
    stated = polish & ~changing & (t > start + 0.3)
    assert np.max(np.abs(f[stated] - f_d[stated])) < 1.0  # within +-1 N ...
    crossing = polish & changing
    assert np.max(np.abs(f[crossing] - f_d[crossing])) < 2.0  # ... and within 2 N while crossing
    outside = np.flatnonzero(polish & (np.abs(f - f_d) > 1.0) & (t > start + 0.3))
    runs = np.split(outside, np.flatnonzero(np.diff(outside) > 1) + 1) if outside.size else []
    assert all(len(run) * 1e-3 <= 0.05 for run in runs)  # no excursion longer than 50 ms
    assert np.any(k == 3000.0) and np.any(k == 20000.0)


@pytest.mark.parametrize(
    ("edit", "pattern"),
    [
        (("outer_radius_m = 0.150", "outer_radius_m = -0.15"), r"path\.outer_radius_m = -0\.15"),
        (
            ("translation_m = [0.0, 0.0, 0.0]", "translation_m = [0.9, 0.0, 0.0]"),
            r"path unreachable from s = ",
        ),
        (("outer_radius_m = 0.150", "outer_radius_m = 0.250"), r"leaves the plate"),
    ],
)
def test_bad_jobs_exit_2_and_change_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: tuple[str, str], pattern: str
) -> None:
    job = tmp_path / "job.toml"
    job.write_text((ROOT / "examples" / "aluminium_plate.toml").read_text().replace(*edit, 1))
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("an earlier run")
    assert polishplan(["run", str(job), "--out", str(out)]) == 2
    assert re.search(pattern, capsys.readouterr().err)
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert (out / "report.json").read_text() == "an earlier run"


def _close(key: str, new: object, old: object) -> None:
    if isinstance(old, float) and isinstance(new, int | float) and not isinstance(new, bool):
        np.testing.assert_allclose(new, old, rtol=1e-9, atol=1e-15, err_msg=key)
    else:
        assert new == old, key


def test_default_run_equals_the_stored_reference(default_run: Path) -> None:
    """Report figures and sampled rows equal the run before the refactoring (rounding).

    New report keys and table columns may appear; every stored one must remain and agree.
    A printed table value may differ by at most one unit of its last printed digit.
    """
    import runpy

    fingerprint = runpy.run_path(str(Path(__file__).with_name("reference_run.py"))).get(
        "fingerprint"
    )
    stored = json.loads((Path(__file__).parent / "data" / "default_run_reference.json").read_text())
    now = fingerprint(default_run)
    for key, old in stored["report"].items():
        assert key in now["report"], key
        _close(key, now["report"][key], old)
    for table in ("trajectory", "force"):
        for column, old_values in stored[table].items():
            new_values = now[table][column]
            assert len(new_values) == len(old_values), column
            for old, new in zip(old_values, new_values, strict=True):
                if column == "segment":
                    assert new == old
                    continue
                digits = len(old.partition(".")[2])
                assert abs(float(new) - float(old)) <= 1.0001 * 10.0**-digits, (column, old, new)


@pytest.mark.parametrize(
    "path",
    [
        'kind = "raster"\npitch_m = 0.01\nclear_aperture_radius_m = 0.03',
        'kind = "spiral"\npitch_m = 0.01\nouter_radius_m = 0.04',
    ],
)
def test_a_raster_or_spiral_job_runs_within_limits(tmp_path: Path, path: str) -> None:
    text = (ROOT / "examples" / "aluminium_plate.toml").read_text()
    head, _, rest = text.partition("[path]")
    job = tmp_path / "job.toml"
    job.write_text(head + "[path]\n" + path + "\n\n[planner]" + rest.partition("[planner]")[2])
    out = tmp_path / "out"
    assert polishplan(["run", str(job), "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert all(report["checks"].values())
    trajectory = read_trajectory_csv(out / "trajectory.csv")
    polish = trajectory["segment"] == "polish"
    r = np.hypot(trajectory["x_m"][polish], trajectory["y_m"][polish])
    limit = 0.03 + 0.005 + 0.01 if "raster" in path else 0.04
    assert r.max() <= limit + 1e-6
