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

import numpy as np

from force_control import (
    ForceTrace,
    compute_safety_figures,
    simulate_signals,
)
from planner import (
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
from process.job_physics import (
    GRAVITY_M_S2,
    ForceSignals,
    compute_force_signals,
    compute_job_removal,
    compute_segment_statistics,
    first_time,
    real_deviation,
)
from process.motion_program import build_motion_program
from process.plots import plot_force, plot_removal, plot_trajectory
from process.removal import (
    RemovalMap,
)
from process.report import (
    ForceReport,
    JobReport,
    RunChecks,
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

    segments = compute_segment_statistics(job, trajectory, trace)
    peak = float(np.max(trace.f_contact_N))
    force = ForceReport(
        per_segment=segments,
        peak_N=peak,
        force_limit_N=job.controller.force_limit_N,
        safety_margin_N=job.controller.force_limit_N - peak,
        first_contact_s=first_time(trace.t_s, trace.f_contact_N > 0.0),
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
    removal, removal_report = compute_job_removal(job, trajectory, trace, f_d, shared)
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
            real_surface_deviation=lambda points, normals: real_deviation(job, points, normals),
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


def _write_removal_csv(path: Path, removal: RemovalMap, radius_m: float) -> None:
    u, v = np.meshgrid(removal.u_m, removal.v_m, indexing="ij")
    inside = np.hypot(u, v) <= radius_m
    write_csv_columns(
        path,
        ("u_m", "v_m", "depth_m"),
        [u[inside], v[inside], removal.depth_m[inside]],
        ("%.4f", "%.4f", "%.6e"),
    )
