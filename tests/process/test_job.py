"""Job files: the examples load; every malformed file names the key, value, range and unit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner import CircleLineCircleParams, FlatPlate, SphericalMirror
from process.exceptions import JobError
from process.job import DEFAULT_JOB_PATH, StiffnessRegion, SurfaceModel, load_job

EXAMPLES = Path(__file__).parents[2] / "examples"


def test_default_job_is_the_papers_experiment() -> None:
    job = load_job()
    assert job.source == str(DEFAULT_JOB_PATH)
    # The file's values, and the defaults for what it leaves out.
    assert job.workpiece == FlatPlate(diameter_m=0.400, thickness_m=0.020)
    assert job.path == CircleLineCircleParams(
        outer_radius_m=0.150, inner_radius_m=0.100, blend_radius_m=0.010
    )
    assert job.surface.stiffness_N_per_m == 20000.0 and job.surface.height_offset_m == 0.0
    assert job.controller.sensor.noise_rms_N == 0.1 and job.controller.sensor.seed == 1
    assert job.planner.feed_m_s == 0.020
    np.testing.assert_array_equal(job.force_N, [10.0])
    assert job.controller.adaptive.initial_position_m == job.nominal_piston_m == 0.015


def test_mirror_job_loads() -> None:
    job = load_job(EXAMPLES / "concave_mirror.toml")
    assert job.workpiece == SphericalMirror(radius_of_curvature_m=1.0, aperture_m=0.4)
    assert job.workpiece.concave and job.workpiece.aperture_radius_m == 0.2
    # The mirror's surface lies R - sqrt(R^2 - r^2) above the vertex at radius r.
    points = job.workpiece.project(np.array([[0.15, 0.0]])).points_m
    np.testing.assert_allclose(points[0, 2], 1.0 - np.sqrt(1.0 - 0.15**2), rtol=1e-12)


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        (
            "outer_radius_m = 0.150",
            "outer_radius_m = -0.15",
            r"path\.outer_radius_m = -0\.15: must be a number in \(0, 10\] \[m\]",
        ),
        (
            "feed_m_s = 0.020 ",
            "feed_m_s = 'fast' ",
            r"planner\.feed_m_s = 'fast': must be a number in \(0, 1\] \[m/s\]",
        ),
        (
            "force_N = 10.0 ",
            "force_N = 80.0 ",
            r"force\.force_N = 80\.0: must be <= force\.controller\.force_limit_N = 50\.0 \[N\]",
        ),
        (
            "diameter_m = 0.400 ",
            "diameter_m = 0.0 ",
            r"workpiece\.diameter_m = 0\.0: must be a number in \(0",
        ),
        ('kind = "plate"', 'kind = "cube"', r"workpiece\.kind = 'cube'"),
        ("laps = 1", "lapz = 1", r"path\.lapz: unknown key"),
        (
            "noise_rms_N = 0.1",
            "noise_rms_N = -1.0",
            r"force\.sensor\.noise_rms_N = -1\.0: must be a number in \[0, 100\] \[N\]",
        ),
        ('type = "adaptive" ', 'type = "fuzzy" ', r"force\.controller\.type = 'fuzzy'"),
        (
            "stiffness_N_per_m = 20000.0",
            "stiffness_N_per_m = -1.0",
            r"surface\.stiffness_N_per_m = -1\.0: must be a number in \(0, 1e\+09\] \[N/m\]",
        ),
        ("[job]", "[jobs]\n[job]", r"jobs: unknown key \(allowed: export, figuring, force"),
    ],
)
def test_bad_jobs_name_the_key(tmp_path: Path, old: str, new: str, pattern: str) -> None:
    text = DEFAULT_JOB_PATH.read_text()
    assert old in text, old
    path = tmp_path / "job.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(JobError, match=pattern) as info:
        load_job(path)
    assert str(path) in str(info.value)


def test_missing_job_file(tmp_path: Path) -> None:
    with pytest.raises(JobError, match="no such job file"):
        load_job(tmp_path / "none.toml")


def test_stiffness_under_the_pad_is_area_weighted() -> None:
    surface = SurfaceModel(
        stiffness_N_per_m=20000.0,
        stiffness_regions=(StiffnessRegion(u_max_m=0.0, stiffness_N_per_m=3000.0),),
    )
    uv = np.array([[-0.05, 0.0], [0.0, 0.0], [0.05, 0.0]])
    k = surface.stiffness_at(uv, pad_radius_m=0.02)
    np.testing.assert_allclose(k[[0, 2]], [3000.0, 20000.0])
    assert k[1] == pytest.approx(0.5 * (3000.0 + 20000.0), rel=0.05)  # half the pad on each
    centre_only = surface.stiffness_at(uv, pad_radius_m=0.0)
    np.testing.assert_allclose(centre_only, [3000.0, 20000.0, 20000.0])


def test_form_error_is_a_radial_polynomial() -> None:
    surface = SurfaceModel(form_error_m=(3e-4, -1e-4))
    uv = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.2]])
    np.testing.assert_allclose(
        surface.form_error_at(uv, 0.2), [0.0, 3e-4 * 0.25 - 1e-4 * 0.0625, 3e-4 - 1e-4]
    )


def test_form_error_moves_the_surface_the_force_loop_meets(tmp_path: Path) -> None:
    from planner import ToolPath, build_circle_line_circle, plan_polishing
    from process.job_run import compute_force_signals
    from robot_description import HybridRobot

    text = DEFAULT_JOB_PATH.read_text().replace(
        "height_offset_m = 0.0", "height_offset_m = 0.0\nform_error_m = [0.0003]"
    )
    (tmp_path / "job.toml").write_text(text)
    job, nominal = load_job(tmp_path / "job.toml"), load_job()
    path = ToolPath(build_circle_line_circle(job.path), job.workpiece)
    trajectory = plan_polishing(HybridRobot(), path, job.planner).trajectory
    with_error = compute_force_signals(job, path, trajectory).y_e
    without = compute_force_signals(nominal, path, trajectory).y_e
    polish = trajectory.mask("polish")
    radius = np.hypot(*trajectory.tip_position_m[polish, :2].T)
    # Proud by c (r / R)^2: met that much earlier along the axis.
    np.testing.assert_allclose(
        without[polish] - with_error[polish], 3e-4 * (radius / 0.2) ** 2, atol=1e-9
    )
