"""Sweep files: parameters, draws, overrides, validation of every case (no cluster here)."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import pytest

from process.cli import main
from process.exceptions import SweepError
from process.job import DEFAULT_JOB_PATH
from process.sweep_file import apply_overrides, load_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _sweep(tmp_path: Path, body: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'[sweep]\njob = "{DEFAULT_JOB_PATH}"\n' + body)
    return path


def test_overrides_set_nested_keys_and_leave_the_base_alone() -> None:
    base = {"surface": {"stiffness_N_per_m": 1.0, "stiffness_regions": [{"u_min_m": 0.0}]}}
    out = apply_overrides(
        base,
        {
            "surface.stiffness_N_per_m": 5.0,
            "force.sensor.seed": 3,
            "surface.stiffness_regions[0].stiffness_N_per_m": 7.0,
        },
    )
    assert out["surface"]["stiffness_N_per_m"] == 5.0
    assert out["force"] == {"sensor": {"seed": 3}}
    assert out["surface"]["stiffness_regions"][0] == {"u_min_m": 0.0, "stiffness_N_per_m": 7.0}
    assert base == {"surface": {"stiffness_N_per_m": 1.0, "stiffness_regions": [{"u_min_m": 0.0}]}}
    with pytest.raises(
        SweepError, match=r"stiffness_regions\[2\]\.u_min_m: .*is not a list element"
    ):
        apply_overrides(base, {"surface.stiffness_regions[2].u_min_m": 0.0})
    with pytest.raises(SweepError, match="is a value, not a table"):
        apply_overrides(base, {"surface.stiffness_N_per_m.x": 0.0})


def test_full_grid_is_the_product_and_each_case_is_the_job_with_its_values(
    tmp_path: Path,
) -> None:
    sweep = load_sweep(
        _sweep(
            tmp_path,
            '[parameters]\n"surface.stiffness_N_per_m" = { grid = [3000.0, 30000.0] }\n'
            '"force.sensor.seed" = { range = [4, 7] }\n',
        )
    )
    assert not sweep.random
    assert [c.values for c in sweep.cases] == [
        {"surface.stiffness_N_per_m": k, "force.sensor.seed": s}
        for k in (3000.0, 30000.0)
        for s in (4, 5, 6)
    ]
    job = sweep.job(sweep.cases[4])
    assert job.surface.stiffness_N_per_m == 30000.0
    assert job.controller.sensor.seed == 5
    # Only surface and force vary: every case has the same trajectory, planned once.
    assert len({c.plan_key for c in sweep.cases}) == 1
    assert len({c.case_hash for c in sweep.cases}) == 6


def test_random_draws_are_seeded_and_case_i_does_not_depend_on_the_count(
    tmp_path: Path,
) -> None:
    body = (
        '[parameters]\n"surface.stiffness_N_per_m" = { log_uniform = [1e3, 1e5] }\n'
        '"surface.height_offset_m" = { uniform = [-0.0005, 0.0005] }\n'
        '"force.sensor.seed" = { range = [0, 20] }\n'
        '"path.passes" = { grid = [1, 2] }\n'
    )
    few = load_sweep(_sweep(tmp_path, "cases = 5\nseed = 3\n" + body, "a.toml"))
    more = load_sweep(_sweep(tmp_path, "cases = 40\nseed = 3\n" + body, "b.toml"))
    other = load_sweep(_sweep(tmp_path, "cases = 5\nseed = 4\n" + body, "c.toml"))
    assert [c.values for c in few.cases] == [c.values for c in more.cases[:5]]
    assert [c.case_hash for c in few.cases] == [c.case_hash for c in more.cases[:5]]
    assert [c.values for c in few.cases] != [c.values for c in other.cases]
    k = [c.values["surface.stiffness_N_per_m"] for c in more.cases]
    h = [c.values["surface.height_offset_m"] for c in more.cases]
    seeds = {c.values["force.sensor.seed"] for c in more.cases}
    assert 1e3 <= min(k) < 1e4 and 1e4 < max(k) <= 1e5
    assert -0.0005 <= min(h) < 0 < max(h) <= 0.0005
    assert seeds <= set(range(20)) and len(seeds) > 10
    # path.passes changes the trajectory: two plans, one per value.
    assert len({c.plan_key for c in more.cases}) == 2


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[parameters]\n"surface.stiffnes_N_per_m" = { grid = [1.0] }\n', "unknown key"),
        (
            '[parameters]\n"surface.stiffness_N_per_m" = { grid = [3000.0, -1.0] }\n',
            r"case 1 .*surface.stiffness_N_per_m = -1.0: must be a number in \(0, 1e\+09\] \[N/m\]",
        ),
        (
            '[parameters]\n"surface.height_offset_m" = { uniform = [-0.1, 0.1] }\ncases = 3\n',
            r"surface.height_offset_m = .*must be a number in \[-0.02, 0.02\] \[m\]",
        ),
        ('[parameters]\n"surface.height_offset_m" = { uniform = [0.0, 0.001] }\n', "need"),
        ('[parameters]\n"force.sensor.seed" = { range = [5, 5] }\n', "hi > lo"),
        ('[parameters]\n"force.sensor.seed" = { steps = [1, 2] }\n', "one of"),
        ('[parameters]\n"stiffness" = { grid = [1.0] }\n', "not a key path"),
        ('cases = 0\n[parameters]\n"force.sensor.seed" = { grid = [1] }\n', "sweep.cases"),
        ('keep = "some"\n[parameters]\n"force.sensor.seed" = { grid = [1] }\n', "sweep.keep"),
        ('colour = 1\n[parameters]\n"force.sensor.seed" = { grid = [1] }\n', "sweep.colour"),
        ("[parameters]\n", "missing or empty"),
        ('[parameters]\n"surface.stiffness_N_per_m" = { grid = [nan] }\n', "no nan"),
    ],
)
def test_bad_sweep_files_name_the_key_and_value(tmp_path: Path, body: str, message: str) -> None:
    # TOML needs [sweep] keys before [parameters]: move bare keys of `body` up.
    lines = body.splitlines()
    top = [line for line in lines if not line.startswith(("[", '"'))]
    rest = [line for line in lines if line.startswith(("[", '"'))]
    path = _sweep(tmp_path, "\n".join([*top, *rest]) + "\n")
    with pytest.raises(SweepError, match=message):
        load_sweep(path)


def test_cli_bad_sweep_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    path = _sweep(tmp_path, '[parameters]\n"surface.stiffness_N_per_m" = { grid = [0.0] }\n')
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "polishplan sweep: error:" in err and "stiffness_N_per_m = 0.0" in err
    assert "Traceback" not in err
    assert not out.exists()
    missing = tmp_path / "missing.toml"
    missing.write_text('[sweep]\njob = "nowhere.toml"\n[parameters]\n"a.b" = { grid = [1] }\n')
    assert main(["sweep", str(missing), "--out", str(out)]) == 2
    assert "cannot read" in capsys.readouterr().err
    # Devices and pipes are refused before anything is read (no memory eaten by /dev/zero).
    assert main(["sweep", "/dev/zero", "--out", str(out)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    pipe = tmp_path / "pipe.toml"
    os.mkfifo(pipe)
    assert main(["sweep", str(pipe), "--out", str(out)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    device_job = tmp_path / "device_job.toml"
    device_job.write_text('[sweep]\njob = "/dev/zero"\n[parameters]\n"a.b" = { grid = [1] }\n')
    assert main(["sweep", str(device_job), "--out", str(out)]) == 2
    assert "sweep.job = '/dev/zero'" in capsys.readouterr().err
    assert not out.exists()
    broken = tmp_path / "broken.toml"
    broken.write_text("[sweep\n")
    assert main(["sweep", str(broken), "--out", str(out)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    good = _sweep(tmp_path, '[parameters]\n"force.sensor.seed" = { grid = [1] }\n', "good.toml")
    assert main(["sweep", str(good), "--out", str(out), "--workers", "0"]) == 2
    assert "--workers 0" in capsys.readouterr().err
    args = ["sweep", str(good), "--out", str(out), "--workers", "2", "--scheduler", "tcp://x:1"]
    assert main(args) == 2
    assert "not with --scheduler" in capsys.readouterr().err
    assert not out.exists()


def test_example_sweep_validates_every_case() -> None:
    sweep = load_sweep(EXAMPLES / "sweep_stiffness.toml")
    with (EXAMPLES / "sweep_stiffness.toml").open("rb") as stream:
        assert tomllib.load(stream)["sweep"]["cases"] == len(sweep.cases)
    k = [c.values["surface.stiffness_N_per_m"] for c in sweep.cases]
    h = [c.values["surface.height_offset_m"] for c in sweep.cases]
    assert min(k) >= 1e3 and max(k) <= 1e5 and max(k) / min(k) > 30
    assert min(h) >= -0.0005 and max(h) <= 0.0005
    assert {c.values["force.sensor.seed"] for c in sweep.cases} == set(range(20))
    assert len({c.plan_key for c in sweep.cases}) == 1  # one trajectory for all


def test_huge_ranges_and_grids_are_counted_before_any_case_is_made(tmp_path: Path) -> None:
    # A range of 2**32 seeds (any seed) was made a tuple (32 GB) and a 10**9-case grid was
    # listed before the count was checked: both ran out of memory (exit 1), after a minute.
    grid = _sweep(
        tmp_path,
        '[parameters]\n"force.sensor.seed" = { range = [0, 100000] }\n'
        '"path.laps" = { range = [1, 10000] }\n',
    )
    with pytest.raises(
        SweepError,
        match=r"the full grid has 999,900,000 cases \(100,000 \(force\.sensor\.seed\) x 9,999 "
        r"\(path\.laps\)\): more than 1,000,000; narrow it, or set \[sweep\] cases",
    ):
        load_sweep(grid)
    draws = _sweep(
        tmp_path,
        'cases = 3\n[parameters]\n"force.sensor.seed" = { range = [0, 4294967296] }\n',
        name="draws.toml",
    )
    seeds = [c.values["force.sensor.seed"] for c in load_sweep(draws).cases]
    assert len(seeds) == 3 and all(0 <= s < 2**32 for s in seeds) and len(set(seeds)) == 3
