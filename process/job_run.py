"""`polishplan run`: plan the job, run the force loop along it, write the results.

Stages: planning (robot, path, time law, approach/retract, verification), force simulation
along the trajectory's time line against the real surface, outputs. The files land all at
once (`StagedOutput`): a run that fails leaves none.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from force_control import (
    ForceTrace,
    compute_force_error_statistics,
    compute_safety_figures,
    simulate_signals,
)
from planner import (
    SEGMENTS,
    PlanResult,
    ToolPath,
    Trajectory,
    build_tool_path,
    plan_polishing,
)
from process._figuring_run import (
    FiguringRun,
    add_preview_maps,
    compute_job_tif,
    local_uv,
    plan_job_figuring,
    predict_job_figuring,
)
from process.background import BackgroundTask
from process.figuring.outputs import plot_figuring, write_dwell_csv, write_residual_csv
from process.figuring.tif import write_tif_csv
from process.force_csv import write_force_csv
from process.job import Job
from process.motion_program import build_motion_program
from process.plots import plot_force, plot_removal, plot_trajectory
from process.removal import (
    PlanetaryHead,
    RemovalMap,
    compute_removal_map,
    compute_removal_map_shared,
)
from process.report import (
    ForceErrorEffect,
    ForceReport,
    JobReport,
    RemovalReport,
    RunChecks,
    SegmentForceReport,
    TifReport,
    build_program_report,
    write_report,
)
from process.staged_output import StagedOutput
from process.tables import table_name, write_csv_columns
from process.trajectory_csv import write_trajectory_csv
from process.visualization import PreviewScene, build_preview_scene, write_preview_html
from robot_description import HybridRobot

__all__ = [
    "GRAVITY_M_S2",
    "RUN_STAGES",
    "ForceSignals",
    "JobResult",
    "build_robot_and_path",
    "compute_force_signals",
    "plan_job",
    "run_job",
]

GRAVITY_M_S2 = 9.81
OUT_OF_REACH_M = 1.0
"""y_e where the tool axis misses the real surface: out of the piston's reach [m]."""

Progress = Callable[[str], None]


RUN_STAGES = (
    "planning: path, dwell map (figuring), IK, time law, approach and retract, verification",
    "force simulation along the trajectory",
    "Preston removal",
    "exporting the motion program",
    "building the preview",
    "writing outputs",
)
"""The stages `run_job` reports to its progress callback, in order (the CLI's bar counts them)."""


@dataclass(frozen=True)
class JobResult:
    """Everything a run produced."""

    plan: PlanResult
    trace: ForceTrace
    report: JobReport
    scene: PreviewScene | None

    @property
    def passed(self) -> bool:
        """All checks of the run held (force bound, limits, program tolerance if exported)."""
        return all(check is not False for check in dataclasses.astuple(self.report.checks))


class ForceSignals(NamedTuple):
    """The force loop's inputs at every servo sample.

    Attributes:
        f_d: Force setpoint [N] (0 off the polishing segment).
        k_e: Contact stiffness under the pad [N/m].
        y_e: Surface position along the piston [m].
        disturbance: Weight change along the tool axis [N].
    """

    f_d: np.ndarray
    k_e: np.ndarray
    y_e: np.ndarray
    disturbance: np.ndarray


def compute_force_signals(job: Job, path: ToolPath, trajectory: Trajectory) -> ForceSignals:
    """F_d, k_e, y_e and the weight disturbance at every servo sample of the trajectory.

    y_e: the real surface's distance along the tool axis from the planned tip, plus the
    piston position at which the planned tip touches the nominal surface. k_e: the stiffness
    map averaged over the pad at the tip's (u, v). The weight: chamber b balances the head
    with the tool vertical; tilted by theta, M g (cos theta - 1) less pushes along the axis.
    """
    real = job.surface.real_workpiece(job.workpiece)
    delta = real.intersect(trajectory.tip_position_m, trajectory.tool_axis)
    m = job.workpiece.placement.matrix
    local = (trajectory.tip_position_m - m[:3, 3]) @ m[:3, :3]
    # A proud surface is met earlier along the axis (the form error is small: along the normal
    # and along the axis are the same to second order).
    delta = delta - job.surface.form_error_at(local[:, :2], job.workpiece.aperture_radius_m)
    y_e = np.where(np.isnan(delta), OUT_OF_REACH_M, job.nominal_piston_m + delta)
    k_e = job.surface.stiffness_at(local[:, :2], job.tool.pad_radius_m)
    polish = trajectory.mask("polish")
    index = np.clip(np.searchsorted(job.force_s_m, trajectory.s_m, side="right") - 1, 0, None)
    f_d = np.where(polish, job.force_N[index], 0.0)
    weight = job.controller.model.mass_kg * GRAVITY_M_S2
    cos_tilt = -trajectory.tool_axis[:, 2]
    return ForceSignals(f_d, k_e, y_e, weight * (cos_tilt - 1.0))


def _segment_statistics(
    job: Job, trajectory: Trajectory, trace: ForceTrace
) -> dict[str, SegmentForceReport]:
    stats = {}
    dt = job.controller.dt_s
    for name in SEGMENTS:
        mask = trajectory.mask(name) & (trace.f_contact_N > 0.0)
        if name == "polish":
            mask = trajectory.mask(name)
        s = compute_force_error_statistics(
            trace.f_contact_N[mask],
            trace.f_desired_N[mask],
            dt,
            force_limit_N=job.controller.force_limit_N,
        )
        stats[name] = SegmentForceReport(
            segment=name, statistics=s, samples=int(np.count_nonzero(mask))
        )
    return stats


def build_robot_and_path(job: Job) -> tuple[HybridRobot, ToolPath]:
    """The job's robot and its polishing path on the workpiece (what planning starts from)."""
    # HybridRobot decides which URDF belongs to the geometry (robot_description.select_urdf).
    return HybridRobot(job.geometry), build_tool_path(job.path, job.workpiece)


def plan_job(job: Job) -> PlanResult:
    """The job's trajectory, planned exactly as `run_job` plans it."""
    robot, path = build_robot_and_path(job)
    if job.figuring is not None:
        return plan_job_figuring(job, robot, path).plan
    return plan_polishing(robot, path, job.planner)


def run_job(
    job: Job,
    out_dir: str | Path | None,
    progress: Progress | None = None,
    plan: PlanResult | None = None,
) -> JobResult:
    """Run the whole job and write its files into `out_dir`.

    Args:
        job: The validated job.
        progress: Called with each stage's name (`RUN_STAGES`).
        plan: The job's plan when it is already known (`plan_job`; a sweep plans once for all
            cases whose robot, workpiece, path and planner agree).
        out_dir: None: only the figures (the force loop, its statistics, the removal); no
            program, preview, plots or files (a sweep's case with `keep = "report"`).

    Raises:
        UnreachablePathError, PathError, WorkpieceError: bad input (nothing written).
        LimitViolationError: the planner could not deliver a trajectory within limits.
    """
    say = progress or (lambda _message: None)
    timings: dict[str, float] = {}
    start = time.perf_counter()

    stages = iter(RUN_STAGES)
    say(next(stages))
    clock = time.perf_counter()
    robot, path = build_robot_and_path(job)
    shared = plan is not None and job.figuring is None  # a sweep's case: its worker shares
    figuring_plan = None
    if job.figuring is not None:  # the plan follows the dwell map: never a shared one
        figuring_plan = plan_job_figuring(job, robot, path)
        plan = figuring_plan.plan
    elif plan is None:
        plan = plan_polishing(robot, path, job.planner)
    trajectory = plan.trajectory
    timings["planning"] = time.perf_counter() - clock

    say(next(stages))
    clock = time.perf_counter()
    signals = compute_force_signals(job, path, trajectory)
    trace = simulate_signals(
        job.controller,
        signals.f_d,
        signals.k_e,
        signals.y_e,
        disturbance_N=signals.disturbance,
        plant=job.plant,
        initial_position_m=0.0,
    )
    f_d = signals.f_d
    del signals  # k_e, y_e and the weight are in the trace now (3 arrays of the job's length)
    timings["force_simulation"] = time.perf_counter() - clock

    segments = _segment_statistics(job, trajectory, trace)
    peak = float(np.max(trace.f_contact_N))
    force = ForceReport(
        per_segment=segments,
        peak_N=peak,
        force_limit_N=job.controller.force_limit_N,
        safety_margin_N=job.controller.force_limit_N - peak,
        first_contact_s=_first_time(trace.t_s, trace.f_contact_N > 0.0),
        plant=type(job.plant).__name__,
        safety=compute_safety_figures(
            trace.f_contact_N,
            trace.k_e_hat_N_per_m,
            trace.k_e_true_N_per_m,
            job.controller.dt_s,
            job.controller.force_limit_N,
        ),
    )

    say(next(stages))
    clock = time.perf_counter()
    removal, removal_report = _compute_removal(job, trajectory, trace, f_d, shared)
    figuring = (
        predict_job_figuring(job, figuring_plan, trajectory, trace) if figuring_plan else None
    )
    timings["removal"] = time.perf_counter() - clock
    if figuring_plan is not None:
        timings.update({f"figuring_{k}": v for k, v in figuring_plan.runtime_s.items()})

    checks = RunChecks(
        force_within_limit=peak <= job.controller.force_limit_N,
        trajectory_within_limits=True,  # the planner raises otherwise
        program_within_tolerance=None,  # no program yet
    )
    report = JobReport(
        job=job.name,
        source=job.source,
        workpiece=job.workpiece.name,
        path_length_m=plan.report.path_length_m,
        duration_s=trajectory.duration_s,
        planner=plan.report,
        force=force,
        checks=checks,
        removal=removal_report,
        program=None,
        runtime_s=timings,
        figuring=figuring.report if figuring else None,
    )
    if out_dir is None:  # figures only: no program, preview, plots or files
        timings["total"] = time.perf_counter() - start
        return JobResult(plan, trace, report, None)

    # The PNGs are drawn in a child process on another core while this one goes on, into the
    # staging folder (a run killed with SIGKILL leaves nothing in /tmp).
    staged = StagedOutput(out_dir).begin()
    try:
        png_dir = staged.scratch("plots")
        plots = BackgroundTask(
            lambda: _write_plots(job, trajectory, trace, removal, png_dir, figuring)
        )
    except BaseException:
        staged.abandon()
        raise
    try:
        say(next(stages))
        clock = time.perf_counter()
        export = build_motion_program(
            robot,
            trajectory,
            f_d,
            job.export,
            job_name=job.name,
            force_limit_N=job.controller.force_limit_N,
        )
        timings["export"] = time.perf_counter() - clock

        say(next(stages))
        clock = time.perf_counter()
        scene = build_preview_scene(
            robot,
            trajectory,
            trace.f_contact_N,
            trace.f_desired_N,
            job.workpiece,
            real_surface_deviation=lambda points, normals: _real_deviation(job, points, normals),
            exaggeration=job.preview_form_exaggeration,
        )
        if figuring is not None and job.figuring is not None:
            add_preview_maps(scene, job, figuring.prediction)
        timings["preview"] = preview_build_s = time.perf_counter() - clock

        say(next(stages))
        clock = time.perf_counter()
        with staged as out:
            rows = job.output.csv_max_rows  # beyond: trajectory.parquet, force.parquet
            n = trajectory.t_s.size
            write_trajectory_csv(
                out.path(table_name("trajectory", n, rows)),
                trajectory,
                local_uv(job, trajectory.tip_position_m),
                csv_max_rows=rows,
            )
            write_tif_csv(out.path("tif.csv"), compute_job_tif(job))
            if figuring is not None:
                write_dwell_csv(out.path("dwell.csv"), figuring.plan.solution)
                write_residual_csv(out.path("residual.csv"), figuring.prediction)
            out.write_text("program.pmc", export.text)
            clock_preview = time.perf_counter()
            write_preview_html(scene, out.path("preview.html"), title=f"polishplan: {job.name}")
            timings["preview"] += time.perf_counter() - clock_preview
            _write_removal_csv(out.path("removal.csv"), removal, job.workpiece.aperture_radius_m)
            write_force_csv(
                out.path(table_name("force", n, rows)), trace, trajectory.s_m, csv_max_rows=rows
            )
            clock_plots = time.perf_counter()
            plots.wait()
            timings["waiting_for_plots"] = time.perf_counter() - clock_plots
            for name in PLOT_NAMES + (("figuring.png",) if figuring else ()):
                shutil.move(png_dir / name, out.path(name))
            timings["outputs"] = (
                time.perf_counter() - clock - (timings["preview"] - preview_build_s)
            )
            timings["total"] = time.perf_counter() - start
            report = dataclasses.replace(
                report,
                checks=dataclasses.replace(
                    checks,
                    program_within_tolerance=(
                        export.max_tip_deviation_m <= job.export.path_tolerance_m
                    ),
                ),
                removal=removal_report,
                program=build_program_report(export),
                runtime_s=timings,
            )
            write_report(out, report)
    finally:
        plots.cancel()
        staged.abandon()  # nothing if the run landed
    return JobResult(plan, trace, report, scene)


PLOT_NAMES = ("removal.png", "force.png", "trajectory.png")


def _write_plots(
    job: Job,
    trajectory: Trajectory,
    trace: ForceTrace,
    removal: RemovalMap,
    directory: Path,
    figuring: FiguringRun | None = None,
) -> None:
    """removal.png, force.png, trajectory.png (and figuring.png) into `directory`.

    Runs in the plotting child (`BackgroundTask`). matplotlib is imported by this module, not
    in the child: a child that imported it (0.6 s) would be the run's critical path.
    """
    g = job.geometry
    plot_removal(
        removal.u_m,
        removal.v_m,
        removal.depth_m,
        local_uv(job, trajectory.tip_position_m[trajectory.mask("polish")]),
        job.workpiece.aperture_radius_m,
        directory / "removal.png",
        title=f"{job.name}: predicted removal (Preston)",
    )
    plot_force(trace, directory / "force.png", title=f"{job.name}: contact force along the path")
    plot_trajectory(
        trajectory.t_s,
        trajectory.feed_m_s,
        trajectory.actuators,
        trajectory.actuator_velocity,
        g.actuator_lower,
        g.actuator_upper,
        g.actuator_velocity_limit,
        directory / "trajectory.png",
        title=f"{job.name}: feed and actuators",
    )
    if figuring is not None:
        plot_figuring(
            directory / "figuring.png",
            figuring.prediction,
            figuring.plan.solution,
            title=f"{job.name}: figuring (residual from the delivered samples and force)",
        )


def _real_deviation(job: Job, points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """How far the real surface stands proud of the nominal one at nominal points [m]."""
    real = job.surface.real_workpiece(job.workpiece)
    along_inward = real.intersect(points_m, -normals)
    form = job.surface.form_error_at(local_uv(job, points_m), job.workpiece.aperture_radius_m)
    return -along_inward + form


def _compute_removal(
    job: Job, trajectory: Trajectory, trace: ForceTrace, desired_N: np.ndarray, shared: bool
) -> tuple[RemovalMap, RemovalReport]:
    """Removal with the simulated force, and the same run at exactly the desired force.

    `shared`: the plan is a sweep's shared one, so the ideal removal is the same in every case
    of the worker that shares it (`compute_removal_map_shared`); else it is computed as is.
    """
    tool = job.tool
    head = PlanetaryHead.from_rpm(
        tool.pad_radius_m, tool.revolution_rpm, tool.rotation_rpm, tool.eccentricity_m
    )
    uv = local_uv(job, trajectory.tip_position_m)
    half = job.workpiece.aperture_radius_m + head.reach_m
    dt = job.controller.dt_s
    common = {"half_width_m": half, "step_m": job.preston.grid_step_m}
    k_p = job.preston.coefficient_m2_per_N
    actual = compute_removal_map(head, k_p, uv, trace.f_contact_N, dt, **common)
    removal = compute_removal_map_shared if shared else compute_removal_map
    ideal = removal(head, k_p, uv, desired_N, dt, **common)
    polish = trajectory.mask("polish")
    step = job.preston.grid_step_m
    index = np.clip(
        np.round((uv[polish] - actual.u_m[0]) / step).astype(int), 0, actual.u_m.size - 1
    )
    along = actual.depth_m[index[:, 0], index[:, 1]]
    along_ideal = ideal.depth_m[index[:, 0], index[:, 1]]
    difference = actual.depth_m - ideal.depth_m
    return actual, RemovalReport(
        peak_depth_m=float(np.max(actual.depth_m)),
        mean_depth_along_path_m=float(np.mean(along)),
        min_depth_along_path_m=float(np.min(along)),
        max_depth_along_path_m=float(np.max(along)),
        ideal_mean_depth_along_path_m=float(np.mean(along_ideal)),
        force_error_effect=ForceErrorEffect(
            max_abs_depth_difference_m=float(np.max(np.abs(difference))),
            relative_rms_along_path=float(
                np.sqrt(np.mean((along - along_ideal) ** 2)) / max(np.mean(along_ideal), 1e-30)
            ),
        ),
        tif=TifReport(
            pad_radius_m=head.pad_radius_m,
            eccentricity_m=head.eccentricity_m,
            revolution_rad_s=head.revolution_rad_s,
            rotation_rad_s=head.rotation_rad_s,
            preston_m2_per_N=k_p,
        ),
        grid_step_m=step,
    )


def _write_removal_csv(path: Path, removal: RemovalMap, radius_m: float) -> None:
    u, v = np.meshgrid(removal.u_m, removal.v_m, indexing="ij")
    inside = np.hypot(u, v) <= radius_m
    write_csv_columns(
        path,
        ("u_m", "v_m", "depth_m"),
        [u[inside], v[inside], removal.depth_m[inside]],
        ("%.4f", "%.4f", "%.6e"),
    )


def _first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if hits.size else None
