"""A figuring job end to end: measured map -> dwell -> feed -> plan -> force loop -> residual."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planner import build_tool_path
from process._figuring_run import local_uv
from process.cli import main as polishplan
from process.job import load_job, parse_job
from process.job_run import plan_job, run_job
from process.tables import read_csv_columns
from process.trajectory_csv import read_trajectory_csv

ROOT = Path(__file__).parents[2]
STEP = 0.002
APERTURE = 0.04


def _write_map(folder: Path, seed: int, *, pixel: float = 1e-3, half: float = 0.06) -> Path:
    """Heights [m] as a .npy grid: astigmatism, coma, power and a mid-frequency ripple."""
    rng = np.random.default_rng(seed)
    n = round(2 * half / pixel) + 1
    axis = (np.arange(n) - (n - 1) / 2) * pixel
    u, v = np.meshgrid(axis, axis[::-1])  # row 0 at the top (+v)
    x, y = u / APERTURE, v / APERTURE
    r2 = x * x + y * y
    a = rng.normal(0.0, 30e-9, 3)
    period, angle = rng.uniform(0.05, 0.08), rng.uniform(0.0, np.pi)
    ripple = 2e-9 * np.cos(2 * np.pi * (u * np.cos(angle) + v * np.sin(angle)) / period)
    heights = a[0] * (x * x - y * y) + a[1] * (3 * r2 - 2) * y + a[2] * r2 + ripple
    path = folder / f"map_{seed}.npy"
    np.save(path, heights)
    return path


def _job_data(map_file: str, **figuring: object) -> dict:
    return {
        "workpiece": {"kind": "plate", "diameter_m": 0.4},
        # Pitch = grid step: a coarser raster prints through (4 mm on this 2 mm grid left
        # 0.25 nm against the dwell map's 0.19 nm).
        "path": {"kind": "raster", "pitch_m": STEP, "clear_aperture_radius_m": 0.075},
        "preston": {"coefficient_m2_per_N": 1e-12, "grid_step_m": STEP},
        "figuring": {
            "measured_surface_file": map_file,
            "clear_aperture_radius_m": APERTURE,
            "pixel_size_m": 1e-3,
            **figuring,
        },
    }


@pytest.mark.parametrize("seed", range(5))
def test_figuring_job_reaches_the_reduction_its_dwell_map_predicts(
    tmp_path: Path, seed: int
) -> None:
    # The raster covers the dwell region (aperture + TIF radius = 70 mm): what the dwell map
    # asks for is delivered, up to the time law, the lines and the simulated force.
    _write_map(tmp_path, seed)
    data = _job_data(f"map_{seed}.npy")
    data["plant"] = {"model": "stated"}  # the linear cylinder: 10x faster (the CLI test below
    # runs the default nonlinear one)
    job = parse_job(data, "figuring.toml", tmp_path)
    result = run_job(job, None)
    figuring = result.report.figuring
    assert figuring is not None
    predicted = figuring.initial_rms_m / figuring.ideal_residual_rms_m
    assert predicted >= 8.0
    assert figuring.reduction_factor == pytest.approx(predicted, rel=0.15)
    assert figuring.delivered_dwell.first_pass.uncovered_time_s == 0.0
    assert result.report.checks.force_within_limit


def test_figuring_job_writes_its_files(tmp_path: Path) -> None:
    _write_map(tmp_path, 0)
    (tmp_path / "job.toml").write_text(
        '[workpiece]\nkind = "plate"\ndiameter_m = 0.4\n'
        '[path]\nkind = "raster"\npitch_m = 0.004\nclear_aperture_radius_m = 0.075\n'
        "[preston]\ncoefficient_m2_per_N = 1e-12\ngrid_step_m = 0.002\n"
        '[figuring]\nmeasured_surface_file = "map_0.npy"\nclear_aperture_radius_m = 0.04\n'
        'pixel_size_m = 0.001\npreview_colouring = "initial_error"\n'
    )
    out = tmp_path / "out"
    result = run_job(load_job(tmp_path / "job.toml"), out)
    assert result.passed
    names = {p.name for p in out.iterdir()}
    assert {"dwell.csv", "residual.csv", "figuring.png", "tif.csv", "trajectory.csv"} <= names
    report = json.loads((out / "report.json").read_text())["figuring"]
    residual = read_csv_columns(out / "residual.csv")
    assert list(residual) == ["u_m", "v_m", "initial_m", "removal_m", "residual_m"]
    assert np.max(np.hypot(residual["u_m"], residual["v_m"])) <= APERTURE + 1e-9
    rms = np.sqrt(np.mean((residual["residual_m"] - residual["residual_m"].mean()) ** 2))
    assert rms == pytest.approx(report["residual_rms_m"], rel=1e-3)
    dwell = read_csv_columns(out / "dwell.csv")
    assert list(dwell) == ["u_m", "v_m", "dwell_s_per_m2"]
    assert np.all(dwell["dwell_s_per_m2"] >= report["min_dwell_s_per_m2"] * (1 - 1e-6))
    for key in ("initial_pv_m", "residual_pv_m", "extra_removal_m", "process_time_s", "feed"):
        assert key in report
    # The preview's two layers: the one the job names is shown, the other one hidden.
    scene = result.scene
    assert scene is not None
    assert {"figuring/initial_error", "figuring/residual"} <= set(scene.objects)
    visible = {name: value for name, key, value in scene.properties if key == "visible"}
    assert visible == {"figuring/initial_error": True, "figuring/residual": False}


def test_u_v_columns_are_the_tip_on_the_surface_of_a_turned_and_shifted_plate(
    tmp_path: Path,
) -> None:
    data = {
        "workpiece": {
            "kind": "plate",
            "diameter_m": 0.4,
            "placement": {"translation_m": [0.03, -0.02, 0.01], "rpy_rad": [0.0, 0.0, 0.7]},
        },
        "path": {"outer_radius_m": 0.12, "inner_radius_m": 0.07},
    }
    job = parse_job(data, "uv.toml", tmp_path)
    plan = plan_job(job)
    trajectory = plan.trajectory
    uv = local_uv(job, trajectory.tip_position_m)
    polish = trajectory.mask("polish")
    # The truth: the planar path's own (u, v) at each sample's arc length.
    path = build_tool_path(job.path, job.workpiece)
    expected = path.planar.evaluate(path.planar_arc_length(trajectory.s_m[polish]))[0]
    np.testing.assert_allclose(uv[polish], expected, atol=job.planner.path_tolerance_m)
    assert np.ptp(uv[polish][:, 0] - trajectory.tip_position_m[polish][:, 0]) > 0.01  # turned
    out = tmp_path / "out"
    result = run_job(job, out)
    assert result.passed
    columns = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_allclose(columns["u_m"], uv[:, 0], atol=1e-7)
    np.testing.assert_allclose(columns["v_m"], uv[:, 1], atol=1e-7)


def test_the_example_reads_the_real_map_as_surface_heights() -> None:
    job = load_job(ROOT / "examples" / "figuring_plate.toml")
    setup = job.figuring
    assert setup is not None
    assert setup.surface.raw.file_format == "4d_h5"
    assert "wedge 0.5" in setup.surface.raw.file_units
    # 52.4 nm RMS read as OPD; the file's wedge (0.5) makes it the surface's 26.2 nm.
    assert setup.surface.rms_m == pytest.approx(26.2e-9, rel=0.01)
    assert setup.pitch_m == 0.005


BAD = [
    ({"measured_surface_file": "nowhere.npy"}, "no such file"),
    ({"measured_surface_file": "map.txt"}, "unknown format '.txt'"),
    ({"pixel_size_m": None}, "set figuring.pixel_size_m"),
    ({"clear_aperture_radius_m": 0.07}, "is smaller than figuring.clear_aperture_radius_m"),
    ({"clear_aperture_radius_m": 0.3}, "figuring.clear_aperture_radius_m = 0.3"),
    ({"remove_terms": ["piston", "coma"]}, "figuring.remove_terms"),
    ({"tif_file": "tif.csv"}, "figuring.tif_file"),
    ({"smoothing_cutoff_fraction": 1.0}, "figuring.smoothing_cutoff_fraction"),
    ({"preview_colouring": "dwell"}, "figuring.preview_colouring"),
    ({"measured_surface_file": "nan.npy"}, "all 121 pixels are invalid"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_figuring_input_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: dict, message: str
) -> None:
    _write_map(tmp_path, 0)
    (tmp_path / "map.txt").write_text("1 2\n3 4\n")
    np.save(tmp_path / "nan.npy", np.full((11, 11), np.nan))
    figuring = {
        "measured_surface_file": "map_0.npy",
        "clear_aperture_radius_m": 0.04,
        "pixel_size_m": 0.001,
        **change,
    }
    lines = ["[figuring]"] + [
        f"{k} = {json.dumps(v)}" for k, v in figuring.items() if v is not None
    ]
    (tmp_path / "job.toml").write_text(
        '[path]\nkind = "raster"\npitch_m = 0.004\n' + "\n".join(lines) + "\n"
    )
    out = tmp_path / "out"
    assert polishplan(["run", str(tmp_path / "job.toml"), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[path]\nouter_radius_m = 0.1\n", "a figuring job needs a path of constant pitch"),
        (
            '[path]\nkind = "raster"\n[planner]\nfeed_min_m_s = 0.05\nfeed_max_m_s = 0.01\n',
            "planner.feed_min_m_s = 0.05: must be below planner.feed_max_m_s = 0.01 [m/s]",
        ),
        (
            '[path]\nkind = "raster"\n[force]\nforce_N = [10.0, 12.0]\ns_m = [0.0, 1.0]\n',
            "a figuring job needs one constant force > 0",
        ),
    ],
)
def test_a_figuring_job_needs_a_pitch_a_feed_range_and_one_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], toml: str, message: str
) -> None:
    _write_map(tmp_path, 0)
    (tmp_path / "job.toml").write_text(
        toml + '[figuring]\nmeasured_surface_file = "map_0.npy"\nclear_aperture_radius_m = 0.04\n'
        "pixel_size_m = 0.001\n"
    )
    out = tmp_path / "out"
    assert polishplan(["run", str(tmp_path / "job.toml"), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_a_raster_short_of_the_dwell_region_gets_the_dwell_inside_its_reach(
    tmp_path: Path,
) -> None:
    # The raster stops at 55 mm, 15 mm short of the aperture + TIF radius (70 mm): the dwell
    # is solved only where the path passes, so none is asked where it never comes.
    from process.figuring.dwell_solver import compute_dwell_bounds, solve_dwell
    from process.figuring.job_figuring import compute_path_region

    _write_map(tmp_path, 1)
    data = _job_data("map_1.npy")
    data["path"]["clear_aperture_radius_m"] = 0.055
    data["plant"] = {"model": "stated"}
    job = parse_job(data, "short.toml", tmp_path)
    setup = job.figuring
    assert setup is not None
    path = build_tool_path(job.path, job.workpiece)
    n = int(np.ceil(path.length / 5e-4)) + 1
    uv = path.planar.evaluate(path.planar_arc_length(np.linspace(0.0, path.length, n)))[0]
    reach = compute_path_region(setup.surface, uv, setup.pitch_m)
    tau_min, tau_max = compute_dwell_bounds(
        setup.pitch_m, job.planner.feed_min_m_s, job.planner.feed_max_m_s
    )
    whole = solve_dwell(
        setup.surface,
        setup.tif,
        force_N=setup.force_N,
        min_dwell_s_per_m2=tau_min,
        max_dwell_s_per_m2=tau_max,
    )
    h = setup.surface.step_m
    outside = float(np.sum(whole.dwell_s_per_m2[~reach]) * h * h)
    assert outside > 0.05 * whole.process_time_s  # the unrestricted map asks it out there
    result = run_job(job, None)
    figuring = result.report.figuring
    assert figuring is not None
    first = figuring.delivered_dwell.first_pass
    assert first.uncovered_time_s < 0.01 * outside
    assert result.report.checks.force_within_limit


def _asked_dwell_s(job) -> float:
    from process.figuring.dwell_solver import compute_dwell_bounds, solve_dwell

    setup = job.figuring
    tau_min, tau_max = compute_dwell_bounds(
        setup.pitch_m, job.planner.feed_min_m_s, job.planner.feed_max_m_s
    )
    return solve_dwell(
        setup.surface,
        setup.tif,
        force_N=setup.force_N,
        min_dwell_s_per_m2=tau_min,
        max_dwell_s_per_m2=tau_max,
        cutoff_fraction=setup.table.smoothing_cutoff_fraction,
    ).process_time_s


@pytest.mark.parametrize("seed", range(5))
def test_the_memory_estimate_of_a_figuring_job_is_below_its_dwell(
    tmp_path: Path, seed: int
) -> None:
    # A lower bound (the budget check refuses only what is certainly too big), weak when the
    # TIF is as large as the aperture (most removal lands outside it: here 0.1-0.2 x).
    from process.resources import TRANSFER_S, estimate_job

    _write_map(tmp_path, seed)
    data = _job_data(f"map_{seed}.npy")
    data["preston"]["coefficient_m2_per_N"] = 5e-14  # hours of dwell
    job = parse_job(data, "estimate.toml", tmp_path)
    polish_s = estimate_job(job).samples / job.planner.servo_rate_hz - TRANSFER_S
    length = job.path.build_planar(job.workpiece).length
    assert length / job.planner.feed_max_m_s <= polish_s <= _asked_dwell_s(job)


def test_the_memory_estimate_of_the_example_figuring_job_follows_its_dwell() -> None:
    # Not length / planner.feed_m_s (20 min against the 1.9 h the map asks): the feed follows
    # the dwell map. Below the dwell asked, and within a factor 2 of it.
    from process.resources import TRANSFER_S, estimate_job

    job = load_job(ROOT / "examples" / "figuring_plate.toml")
    polish_s = estimate_job(job).samples / job.planner.servo_rate_hz - TRANSFER_S
    asked = _asked_dwell_s(job)  # on the whole disc (7 630 s in the raster's reach)
    length = job.path.build_planar(job.workpiece).length
    assert polish_s > 2.0 * length / job.planner.feed_m_s
    assert 0.5 * asked <= polish_s <= asked
