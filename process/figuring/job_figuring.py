"""Figuring in `polishplan run`: dwell map -> feed along the path -> plan -> one correction.

1. The dwell map is solved for the placed error (`solve_dwell`), with the bounds the path's
   pitch and `[planner] feed_min_m_s ... feed_max_m_s` impose, on the nodes the path reaches
   (within half a pitch of it: `compute_path_region`), so no dwell is asked where the tool
   never goes.
2. The feed along the path follows it: v(s) = clip(1 / (p tau(u(s), v(s))), ...)
   (`compute_feed_profile`), and the planner times the path with that feed as its cap.
3. The plan delivers another dwell than asked: where a limit binds the time law goes slower
   (dt (1 - v_delivered / v_commanded) seconds too many per servo sample); the path does not
   pass every node of the dwell region (the delivered samples' rounding: counted and
   reported, not correctable); the feed saturates at its bounds; the
   lines are discrete. The removal difference (the delivered samples' removal at the setpoint
   force minus the dwell map's where the path goes) holds the rest (`DwellDifference`).
4. One correction pass (when that difference's RMS exceeds a quarter of the dwell map's own
   residual): the dwell is solved once more for the error less the difference, and the path
   is planned again with the new feed. The difference comes mostly from the path's shape,
   its reach and the limits, so the second plan makes about the same one at the same places;
   it is measured and reported again. If its samples leave more residual at the setpoint
   force than the first plan's, the first plan is kept.

The removal prediction itself (`predict_from_samples`) is made later from the delivered
servo samples and the simulated contact force, never from the dwell map.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner import PlannerLimits, PlanResult, ToolPath, Trajectory, plan_polishing
from process.figuring.dwell_solver import DwellSolution, compute_dwell_bounds, solve_dwell
from process.figuring.feed_profile import FeedProfile, compute_feed_profile
from process.figuring.setup import FiguringSetup
from process.figuring.surface_map import PlacedSurface
from process.removal import convolve_same, deposit_bilinear
from robot_description import HybridRobot

__all__ = [
    "CORRECTION_THRESHOLD",
    "DwellDifference",
    "FiguringPlan",
    "compute_path_region",
    "measure_dwell_difference",
    "plan_figuring",
]

FloatArray = NDArray[np.float64]
PATH_SAMPLE_M = 5e-4
"""Spacing of the feed profile's points along the path [m] (half the default grid step)."""
CORRECTION_THRESHOLD = 0.25
"""Correct when the extra removal's RMS over the aperture exceeds this share of the dwell
map's predicted residual RMS (below it, the difference changes the residual by < 3 %)."""
SLOW = 0.99
"""A sample is slowed when it is delivered below this share of the commanded feed."""


@dataclass(frozen=True, kw_only=True)
class DwellDifference:
    """How the dwell a plan delivers differs from the dwell map it was asked for.

    Attributes:
        asked_time_s: The dwell map's total, sum tau h^2 over the dwell region [s].
        delivered_time_s: The planned polishing segment's duration [s].
        time_law_excess_s: Time spent beyond what the commanded feed takes, where the time
            law went slower (limits binding, the ramps at the path's ends) [s].
        slowed_path_fraction: Share of the polishing path's length delivered below 99 % of
            the commanded feed [-].
        slow_regions: Stretches outside the ramps where the feed dropped (the plan report's
            `feed.slow_regions` say where and which limit).
        uncovered_time_s: Dwell the map asks for where the path does not go (farther than
            half a pitch from every polishing sample: past the path's last line, within the TIF's
            reach of the aperture): not delivered, and no correction can deliver it [s].
        uncovered_max_radius_m: Farthest such node from the workpiece centre [m] (0: none).
        rms_removal_difference_m: RMS over the clear aperture of (removal of the delivered
            samples at the setpoint force - removal of the dwell map where the path goes),
            about its mean (a uniform difference is a piston): what the time law, the feed's
            bounds and the discrete lines change [m].
        max_removal_difference_m: Its largest magnitude about the mean [m].
        max_difference_at_uv_m: (u, v) of the largest [m].
        setpoint_residual_rms_m: The residual RMS the plan's samples leave at the setpoint
            force (the run's prediction uses the simulated force instead) [m].
    """

    asked_time_s: float
    delivered_time_s: float
    time_law_excess_s: float
    slowed_path_fraction: float
    slow_regions: int
    uncovered_time_s: float
    uncovered_max_radius_m: float
    rms_removal_difference_m: float
    max_removal_difference_m: float
    max_difference_at_uv_m: tuple[float, float]
    setpoint_residual_rms_m: float


@dataclass(frozen=True, kw_only=True, eq=False)
class FiguringPlan:
    """A figuring job's plan and the dwell it was planned for.

    Attributes:
        plan: The planned trajectory (the corrected one when a correction was made).
        solution: The dwell map the plan's feed follows.
        first_solution: The first dwell map (solved for the measured error itself).
        feed: The feed profile the plan follows.
        first_pass: The delivered dwell's difference on the first plan.
        corrected_pass: On the corrected plan (None: no correction was made). When it left
            more than the first (at the setpoint force), the first plan is the one kept.
        correction: Why a correction was or was not made.
        solved: Every dwell map solved (two with a correction).
        runtime_s: Wall time per step [s].
    """

    plan: PlanResult
    solution: DwellSolution
    first_solution: DwellSolution
    feed: FeedProfile
    first_pass: DwellDifference
    corrected_pass: DwellDifference | None
    correction: str
    solved: tuple[DwellSolution, ...]
    runtime_s: dict[str, float]


def compute_path_region(
    surface: PlacedSurface, uv_m: FloatArray, pitch_m: float
) -> NDArray[np.bool_]:
    """The grid's nodes the path covers: within half a pitch of a point of it.

    A line stands for the band of half a pitch on either side; the points must lie closer
    together than the grid's step.
    """
    visited = deposit_bilinear(uv_m, np.ones(uv_m.shape[0]), surface.u_m)
    distance_m = ndimage.distance_transform_edt(visited <= 0.0) * surface.step_m
    covered: NDArray[np.bool_] = distance_m <= 0.5 * pitch_m + 1e-9
    return covered


def _path_uv(path: ToolPath) -> FloatArray:
    n = max(int(np.ceil(path.length / PATH_SAMPLE_M)), 2) + 1
    return path.planar.evaluate(path.planar_arc_length(np.linspace(0.0, path.length, n)))[0]


def _feed_profile(
    setup: FiguringSetup, solution: DwellSolution, path: ToolPath, limits: PlannerLimits
) -> FeedProfile:
    n = max(int(np.ceil(path.length / PATH_SAMPLE_M)), 2) + 1
    s = np.linspace(0.0, path.length, n)
    uv = path.planar.evaluate(path.planar_arc_length(s))[0]
    return compute_feed_profile(
        solution.u_m,
        solution.v_m,
        solution.dwell_s_per_m2,
        s,
        uv,
        pitch_m=setup.pitch_m,
        feed_min_m_s=limits.feed_min_m_s,
        feed_max_m_s=limits.feed_max_m_s,
    )


def _surface_uv(trajectory: Trajectory, placement_matrix: FloatArray) -> FloatArray:
    m = placement_matrix
    return ((trajectory.tip_position_m - m[:3, 3]) @ m[:3, :3])[:, :2]


def measure_dwell_difference(
    setup: FiguringSetup,
    plan: PlanResult,
    solution: DwellSolution,
    feed: FeedProfile,
    placement_matrix: FloatArray,
    dt_s: float,
) -> tuple[DwellDifference, FloatArray]:
    """The delivered dwell's difference from `solution`'s, and its removal difference [m].

    The removal difference (delivered samples at the setpoint force, minus the removal of the
    dwell map where the path goes) holds what the plan changes: the time law's slow
    stretches, the feed's saturation at its bounds, the discrete lines. Dwell the map asks for
    where the path does not go is counted apart (`uncovered_time_s`): the solver's dwell
    region is restricted to the path's reach (`compute_path_region` on the path's points),
    and the delivered samples may still miss a node of it by the grid's rounding.
    """
    trajectory = plan.trajectory
    polish = trajectory.mask("polish")
    delivered = trajectory.path_speed_m_s[polish]
    share = np.clip(delivered / feed(trajectory.s_m[polish]), 0.0, 1.0)
    uv = _surface_uv(trajectory, placement_matrix)[polish]
    surface = setup.surface
    deposited = deposit_bilinear(uv, np.full(uv.shape[0], setup.force_N * dt_s), surface.u_m)
    h = surface.step_m
    covered = compute_path_region(surface, uv, setup.pitch_m)
    lost = solution.region & ~covered
    u, v = np.meshgrid(surface.u_m, surface.v_m, indexing="ij")
    reachable = np.where(covered, solution.dwell_s_per_m2, 0.0)
    asked = setup.force_N * h * h * convolve_same(reachable, setup.tif.rate_m_per_s_per_N)
    removal = convolve_same(deposited, setup.tif.rate_m_per_s_per_N)
    difference = removal - asked
    left = surface.error_m[surface.aperture] - removal[surface.aperture]
    inside = difference[surface.aperture]
    centred = np.where(surface.aperture, difference - inside.mean(), 0.0)
    iu, iv = np.unravel_index(int(np.argmax(np.abs(centred))), centred.shape)
    length = delivered * dt_s
    report = DwellDifference(
        asked_time_s=solution.process_time_s,
        delivered_time_s=float(polish.sum() * dt_s),
        time_law_excess_s=float(np.sum(dt_s * (1.0 - share))),
        slowed_path_fraction=float(np.sum(length[share < SLOW]) / max(np.sum(length), 1e-300)),
        slow_regions=len(plan.report.feed.slow_regions),
        uncovered_time_s=float(np.sum(solution.dwell_s_per_m2[lost]) * h * h),
        uncovered_max_radius_m=float(np.max(np.hypot(u, v)[lost])) if np.any(lost) else 0.0,
        rms_removal_difference_m=float(np.std(inside)),
        max_removal_difference_m=float(np.abs(centred[iu, iv])),
        max_difference_at_uv_m=(float(surface.u_m[iu]), float(surface.v_m[iv])),
        setpoint_residual_rms_m=float(np.std(left)),
    )
    return report, difference


def plan_figuring(
    setup: FiguringSetup,
    robot: HybridRobot,
    path: ToolPath,
    limits: PlannerLimits,
    placement_matrix: FloatArray,
) -> FiguringPlan:
    """Solve the dwell, plan the path with its feed, measure the difference, correct once.

    Raises:
        DwellError: The dwell problem is ill-posed (bounds, grid).
        PlannerError: As `plan_polishing`.
    """
    timings: dict[str, float] = {}
    table = setup.table
    tau_min, tau_max = compute_dwell_bounds(setup.pitch_m, limits.feed_min_m_s, limits.feed_max_m_s)
    reach = compute_path_region(setup.surface, _path_uv(path), setup.pitch_m)

    def solve(surface: PlacedSurface) -> DwellSolution:
        return solve_dwell(
            surface,
            setup.tif,
            force_N=setup.force_N,
            min_dwell_s_per_m2=tau_min,
            max_dwell_s_per_m2=tau_max,
            cutoff_fraction=table.smoothing_cutoff_fraction,
            max_iterations=table.max_iterations,
            region=reach,
        )

    def plan_for(solution: DwellSolution) -> tuple[FeedProfile, PlanResult]:
        """The feed of a dwell map along the path, and the plan with it (timed)."""
        clock = time.perf_counter()
        feed = _feed_profile(setup, solution, path, limits)
        plan = plan_polishing(robot, path, limits, feed_profile=feed)
        timings["planning"] = timings.get("planning", 0.0) + time.perf_counter() - clock
        return feed, plan

    clock = time.perf_counter()
    first_solution = solve(setup.surface)
    solved: tuple[DwellSolution, ...] = (first_solution,)
    timings["dwell_solver"] = time.perf_counter() - clock
    feed, plan = plan_for(first_solution)
    first, difference = measure_dwell_difference(
        setup, plan, first_solution, feed, placement_matrix, limits.dt_s
    )

    def result(
        solution: DwellSolution, corrected: DwellDifference | None, correction: str
    ) -> FiguringPlan:
        return FiguringPlan(
            plan=plan,
            solution=solution,
            first_solution=first_solution,
            feed=feed,
            first_pass=first,
            corrected_pass=corrected,
            correction=correction,
            solved=solved,
            runtime_s=timings,
        )

    limit = CORRECTION_THRESHOLD * first_solution.residual_rms_m
    if not table.correction_pass:
        return result(first_solution, None, "off (figuring.correction_pass = false)")
    if first.rms_removal_difference_m <= limit:
        return result(
            first_solution,
            None,
            f"not needed: the delivered dwell's removal differs by "
            f"{first.rms_removal_difference_m:.3g} m RMS, "
            f"is within {CORRECTION_THRESHOLD:g} x the dwell map's residual "
            f"{first_solution.residual_rms_m:.3g} m RMS",
        )
    del plan  # the first trajectory's memory, before the second is planned
    clock = time.perf_counter()
    target = np.where(setup.surface.aperture, setup.surface.error_m - difference, np.nan)
    solution = solve(dataclasses.replace(setup.surface, error_m=target))
    solved = (first_solution, solution)
    timings["dwell_solver"] += time.perf_counter() - clock
    feed, plan = plan_for(solution)
    second, _ = measure_dwell_difference(setup, plan, solution, feed, placement_matrix, limits.dt_s)
    made = (
        f"made: the delivered dwell's removal differed by {first.rms_removal_difference_m:.3g} "
        f"m RMS, over {CORRECTION_THRESHOLD:g} x the dwell map's residual; solved again for "
        "the error less that difference and planned again"
    )
    if second.setpoint_residual_rms_m > first.setpoint_residual_rms_m:
        # The pass made it worse: plan the first dwell map again (the plan is deterministic;
        # holding the first trajectory through the second plan would double the memory).
        del plan
        feed, plan = plan_for(first_solution)
        return result(
            first_solution,
            second,
            f"{made}, but it left {second.setpoint_residual_rms_m:.3g} m RMS against the "
            f"first plan's {first.setpoint_residual_rms_m:.3g} m: the first plan is kept",
        )
    return result(
        solution,
        second,
        f"{made}: the residual at the setpoint force went from "
        f"{first.setpoint_residual_rms_m:.3g} to {second.setpoint_residual_rms_m:.3g} m RMS",
    )
