"""Figuring's steps in `polishplan run` (`process.job_run`): plan, predict, TIF, preview layers."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from force_control import ForceTrace
from planner import ToolPath, Trajectory
from process.figuring.job_figuring import FiguringPlan, plan_figuring
from process.figuring.prediction import FiguringPrediction, predict_from_samples
from process.figuring.report import FiguringReport, build_figuring_report
from process.figuring.tif import ToolInfluence, compute_preston_tif
from process.job import Job
from process.removal import PlanetaryHead
from process.visualization import PreviewScene
from robot_description import HybridRobot

__all__ = [
    "FiguringRun",
    "add_preview_maps",
    "compute_job_tif",
    "local_uv",
    "plan_job_figuring",
    "predict_job_figuring",
]


def local_uv(job: Job, points_m: np.ndarray) -> np.ndarray:
    """Points (n x 3, world) in the workpiece's surface coordinates (u, v) [m]."""
    m = job.workpiece.placement.matrix
    return ((points_m - m[:3, 3]) @ m[:3, :3])[:, :2]


def plan_job_figuring(job: Job, robot: HybridRobot, path: ToolPath) -> FiguringPlan:
    """The dwell map, the feed along the job's path, the plan, the one correction."""
    if job.figuring is None:
        raise ValueError("not a figuring job")
    return plan_figuring(job.figuring, robot, path, job.planner, job.workpiece.placement.matrix)


class FiguringRun(NamedTuple):
    """A figuring job's plan, the removal its delivered samples predict, and the figures."""

    plan: FiguringPlan
    prediction: FiguringPrediction
    report: FiguringReport


def predict_job_figuring(
    job: Job, figuring: FiguringPlan, trajectory: Trajectory, trace: ForceTrace
) -> FiguringRun:
    """The removal of the delivered servo samples under the simulated force, and its report."""
    setup = job.figuring
    if setup is None:
        raise ValueError("not a figuring job")
    uv = local_uv(job, trajectory.tip_position_m)
    prediction = predict_from_samples(
        setup.surface, setup.tif, uv, trace.f_contact_N, job.controller.dt_s
    )
    report = build_figuring_report(
        setup.surface,
        figuring.solution,
        prediction,
        clear_aperture_radius_m=setup.table.clear_aperture_radius_m,
        pitch_m=setup.pitch_m,
        tif_source=setup.tif.source,
        plan=figuring,
        feed_bounds_m_s=(job.planner.feed_min_m_s, job.planner.feed_max_m_s),
        process_time_s=float(np.count_nonzero(trajectory.mask("polish")) * job.controller.dt_s),
        smoothing_cutoff_fraction=setup.table.smoothing_cutoff_fraction,
    )
    return FiguringRun(figuring, prediction, report)


def compute_job_tif(job: Job) -> ToolInfluence:
    """The TIF per newton the job's predictions use (tif.csv)."""
    if job.figuring is not None:
        return job.figuring.tif
    tool = job.tool
    head = PlanetaryHead.from_rpm(
        tool.pad_radius_m, tool.revolution_rpm, tool.rotation_rpm, tool.eccentricity_m
    )
    return compute_preston_tif(head, job.preston.coefficient_m2_per_N, job.preston.grid_step_m)


def add_preview_maps(scene: PreviewScene, job: Job, prediction: FiguringPrediction) -> None:
    """The initial-error and residual layers of the preview (one shown, one hidden)."""
    from process.figuring.preview_maps import add_figuring_maps  # meshcat's geometry

    if job.figuring is None:
        return
    add_figuring_maps(
        scene,
        job.workpiece,
        prediction.u_m,
        prediction.v_m,
        prediction.initial_m,
        prediction.residual_m,
        job.figuring.table.preview_colouring,
    )
