"""The physics of a job along its plan: the force loop's inputs and the Preston removal.

What `run_job` computes between planning and the outputs: the setpoint, the contact stiffness,
the surface's position and the weight change at every servo sample (`compute_force_signals`),
the force statistics per segment, and the removal with the simulated force beside the removal
at exactly the desired force.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from force_control import ForceTrace, compute_force_error_statistics
from force_control.pneumatic_plant import GRAVITY_M_S2
from planner import SEGMENTS, ToolPath, Trajectory
from process._figuring_run import local_uv
from process.job import Job
from process.removal import (
    PlanetaryHead,
    RemovalMap,
    compute_removal_map,
    compute_removal_map_shared,
)
from process.report import ForceErrorEffect, RemovalReport, SegmentForceReport, TifReport

__all__ = [
    "GRAVITY_M_S2",
    "ForceSignals",
    "compute_force_signals",
    "compute_job_removal",
    "compute_segment_statistics",
    "first_time",
    "real_deviation",
]

OUT_OF_REACH_M = 1.0
"""y_e where the tool axis misses the real surface: out of the piston's reach [m]."""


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


def compute_segment_statistics(
    job: Job, trajectory: Trajectory, trace: ForceTrace
) -> dict[str, SegmentForceReport]:
    """Force error statistics per segment (in contact; the whole polish segment)."""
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


def real_deviation(job: Job, points_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """How far the real surface stands proud of the nominal one at nominal points [m]."""
    real = job.surface.real_workpiece(job.workpiece)
    along_inward = real.intersect(points_m, -normals)
    form = job.surface.form_error_at(local_uv(job, points_m), job.workpiece.aperture_radius_m)
    return -along_inward + form


def compute_job_removal(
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


def first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    """The first time where `mask` holds (None: never) [s]."""
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if hits.size else None
