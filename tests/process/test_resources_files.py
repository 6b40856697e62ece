"""Files a job names, checked before they are loaded: mesh and map sizes against the budget."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from planner import MeshWorkpiece
from process.cli import main as polishplan
from process.exceptions import JobError
from process.figuring.exceptions import MeasuredSurfaceError
from process.figuring.readers import read_measured_surface
from process.job import DEFAULT_JOB_PATH, load_job
from process.resources import (
    BASE_MEMORY_B,
    MAX_PROGRAM_FILE_BYTES,
    MEMORY_PER_MESH_FACE_B,
    ResourceError,
    check_input_file,
    estimate_job,
    estimate_mesh_faces,
    use_memory_budget,
)


def _grid_mesh(cells: int) -> trimesh.Trimesh:
    x = np.linspace(-0.2, 0.2, cells + 1)
    u, v = np.meshgrid(x, x)
    vertices = np.column_stack([u.ravel(), v.ravel(), 1e-3 * np.sin(20.0 * u.ravel())])
    k = cells + 1
    i = np.arange(cells)
    a = (i[:, None] * k + i[None, :]).ravel()
    faces = np.concatenate(
        [np.column_stack([a, a + 1, a + k]), np.column_stack([a + 1, a + k + 1, a + k])]
    )
    return trimesh.Trimesh(vertices, faces, process=False)


@pytest.mark.parametrize(
    ("suffix", "exact"),
    [("stl", True), ("ply", True), ("obj", False), ("ascii.stl", False)],
)
def test_the_triangle_estimate_is_exact_or_a_lower_bound(
    tmp_path: Path, suffix: str, exact: bool
) -> None:
    mesh = _grid_mesh(60)  # 7 200 triangles
    path = tmp_path / f"m.{suffix}"
    if suffix == "ascii.stl":
        path.write_text(trimesh.exchange.stl.export_stl_ascii(mesh))
    else:
        mesh.export(path)
    faces = estimate_mesh_faces(path)
    assert faces == len(mesh.faces) if exact else 0 < faces <= len(mesh.faces)


def _mesh_job(tmp_path: Path, mesh: Path) -> Path:
    job = tmp_path / "job.toml"
    job.write_text(f'[workpiece]\nkind = "mesh"\nmesh_file = "{mesh.name}"\n')
    return job


def test_a_mesh_over_the_budget_is_refused_before_it_is_loaded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    mesh = tmp_path / "big.stl"
    _grid_mesh(200).export(mesh)  # 80 000 triangles, 4 MB
    need = BASE_MEMORY_B + 80_000 * MEMORY_PER_MESH_FACE_B
    loads = []
    original = MeshWorkpiece.load

    def load(cls, *args, **kwargs):
        loads.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(MeshWorkpiece, "load", classmethod(load))
    job = _mesh_job(tmp_path, mesh)
    out = tmp_path / "out"
    budget = f"{(need - 2**20) // 2**20}M"
    assert polishplan(["run", str(job), "--out", str(out), "--max-memory", budget]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "workpiece.mesh_file" in err[0] and "80,000 triangles" in err[0]
    assert "--max-memory" in err[0]
    assert loads == [] and not out.exists()
    # Within the budget the same file is loaded.
    with use_memory_budget(need + 2**20):
        assert len(load_job(job).workpiece.mesh.faces) == 80_000
    assert len(loads) == 1


def test_a_fifo_as_the_mesh_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "m.stl"
    os.mkfifo(fifo)
    with pytest.raises(JobError, match=r"workpiece\.mesh_file = .*not a regular file"):
        load_job(_mesh_job(tmp_path, fifo))


def test_a_run_holding_a_mesh_counts_its_triangles(tmp_path: Path) -> None:
    mesh = tmp_path / "plate.stl"
    _grid_mesh(100).export(mesh)
    job = load_job(_mesh_job(tmp_path, mesh))
    plain = estimate_job(load_job(DEFAULT_JOB_PATH))
    estimate = estimate_job(job)
    assert "20,000 mesh triangles" in estimate.drivers
    assert estimate.memory_bytes >= 20_000 * MEMORY_PER_MESH_FACE_B + BASE_MEMORY_B
    assert "mesh" not in plain.drivers


def test_a_measured_map_is_checked_before_it_is_read(tmp_path: Path) -> None:
    fifo = tmp_path / "map.h5"
    os.mkfifo(fifo)
    with pytest.raises(MeasuredSurfaceError, match="not a regular file"):
        read_measured_surface(fifo)
    (tmp_path / "folder.npy").mkdir()
    with pytest.raises(MeasuredSurfaceError, match="is a folder"):
        read_measured_surface(tmp_path / "folder.npy")
    grid = tmp_path / "map.npy"
    np.save(grid, np.zeros((400, 400)))  # 1.28 MB
    assert read_measured_surface(grid).heights_m.shape == (400, 400)
    with (
        use_memory_budget(BASE_MEMORY_B + 2**20),
        pytest.raises(MeasuredSurfaceError, match=r"figuring\.measured_surface_file.*--max-memory"),
    ):
        read_measured_surface(grid)


def test_one_input_file_check_with_each_callers_limit(tmp_path: Path) -> None:
    program = tmp_path / "program.pmc"
    program.write_bytes(b";" * (5 * 2**20))  # over the 4 MiB of a job file
    check_input_file(program, "program file", MAX_PROGRAM_FILE_BYTES)  # a program may be 1 GiB
    with pytest.raises(ResourceError, match=r"job file = .*5 MiB; may be at most 4 MiB"):
        check_input_file(program, "job file")
    check_input_file(tmp_path / "missing.toml", "job file")  # left to the loader's message


def _longest_stretch_lines(rule: str, step_s: float) -> int:
    """The lines of the longest stretch between rest points the exporter would write."""
    from planner import (
        CircleLineCircleParams,
        FlatPlate,
        ToolPath,
        build_circle_line_circle,
        plan_polishing,
    )
    from process.pvt_segments import select_boundaries
    from robot_description import HybridRobot

    robot = HybridRobot()
    path = ToolPath(build_circle_line_circle(CircleLineCircleParams()), FlatPlate())
    trajectory = plan_polishing(robot, path).trajectory
    force = np.where(trajectory.mask("polish"), 10.0, 0.0)
    plan = select_boundaries(
        robot, trajectory, force, tolerance_m=2e-5, max_segment_s=step_s, rule=rule
    )
    starts = [0, *[k for k in np.flatnonzero(plan.rest[plan.bounds[:-1]]) if k]]
    return int(np.max(np.diff([*starts, len(plan.bounds) - 1])))


@pytest.mark.parametrize(("rule", "step_s"), [("fixed", 0.02), ("longest", 4.0959998)])
def test_the_program_line_bound_never_exceeds_the_exporters_count(rule: str, step_s: float) -> None:
    from types import SimpleNamespace

    from planner import CircleLineCircleParams, FlatPlate, PlannerLimits
    from process.motion_program import ExportSettings
    from process.resources import check_program_lines

    actual = _longest_stretch_lines(rule, step_s)

    def job(limit: int) -> SimpleNamespace:
        export = ExportSettings(segment_rule=rule, lines_per_program=max(limit, 10))
        return SimpleNamespace(
            export=export,
            path=CircleLineCircleParams(),
            workpiece=FlatPlate(),
            planner=PlannerLimits(),
        )

    check_program_lines(job(actual))  # what the exporter needs passes
    if rule == "fixed":  # the bound is close: 20 ms a line along 1.6 m at 20 mm/s
        with pytest.raises(ResourceError, match=r"needs at least 4,03\d lines of 20 ms"):
            check_program_lines(job(4000))
        assert 4000 < actual < 1.2 * 4032


def test_a_program_too_long_for_lines_per_program_is_refused_before_the_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import process.job_run

    def never(*args, **kwargs):
        raise AssertionError("run_job was called")

    monkeypatch.setattr(process.job_run, "run_job", never)
    job = tmp_path / "job.toml"
    job.write_text(
        DEFAULT_JOB_PATH.read_text().replace("laps = 1", "laps = 16")
        + '\n[export]\nsegment_rule = "fixed"\n'
    )
    assert polishplan(["run", str(job), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "export.lines_per_program = 20000" in err[0]
    assert "62,9" in err[0] and 'export.mode = "rotary"' in err[0]
    assert not (tmp_path / "out").exists()
