"""report.json's `figuring` section, as typed figures (written by `process.report`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from process.figuring.dwell_solver import CUTOFF_FRACTION, DwellSolution
from process.figuring.feed_profile import FeedProfile
from process.figuring.job_figuring import DwellDifference, FiguringPlan
from process.figuring.prediction import FiguringPrediction
from process.figuring.surface_map import PlacedSurface

__all__ = [
    "DeliveredDwellReport",
    "DwellSolverReport",
    "FeedStatistics",
    "FiguringReport",
    "build_figuring_report",
]


@dataclass(frozen=True, kw_only=True)
class DwellSolverReport:
    """The dwell solver's run (the last one when a correction was made).

    Attributes:
        method: The algorithm.
        iterations: Iterations of each solve (two with a correction).
        converged: Each solve stopped on its tolerance, not on the iteration limit.
        time_s: Wall time of all solves [s].
        smoothing_cutoff_fraction: The smoothing's corner [-].
    """

    method: str
    iterations: tuple[int, ...]
    converged: tuple[bool, ...]
    time_s: float
    smoothing_cutoff_fraction: float


@dataclass(frozen=True, kw_only=True)
class FeedStatistics:
    """The commanded feed profile along the path (velocity mode) and the delivered feed.

    Attributes:
        commanded_mean_m_s, commanded_min_m_s, commanded_max_m_s: Of the profile [m/s].
        saturated_at_feed_min_fraction: Path length share where the dwell asked for a feed
            below feed_min (less dwell delivered than asked) [-].
        saturated_at_feed_max_fraction: Share where it asked for more than feed_max (the
            minimum dwell: more delivered than asked) [-].
        limits_slowed_fraction: Share of the path delivered below 99 % of the commanded feed
            (actuator limits, and the ramps at the path's ends) [-].
        feed_min_m_s, feed_max_m_s: The bounds ([planner]) [m/s].
    """

    commanded_mean_m_s: float
    commanded_min_m_s: float
    commanded_max_m_s: float
    saturated_at_feed_min_fraction: float
    saturated_at_feed_max_fraction: float
    limits_slowed_fraction: float
    feed_min_m_s: float
    feed_max_m_s: float


@dataclass(frozen=True, kw_only=True)
class DeliveredDwellReport:
    """Where the delivered dwell differed from the asked, and the one correction pass.

    Attributes:
        first_pass: The first plan against its dwell map.
        corrected_pass: The corrected plan against its own (None: no correction).
        correction: Whether a correction was made, and why.
    """

    first_pass: DwellDifference
    corrected_pass: DwellDifference | None
    correction: str


@dataclass(frozen=True, kw_only=True)
class FiguringReport:
    """The figuring figures of a run (heights in m, over the clear aperture).

    Attributes:
        measured_surface_file: The map.
        file_format: Its reader ("4d_h5", "zygo_datx", ...).
        file_units: The file's own height unit, in words (and the wedge, where applied).
        pixel_size_m: The pixel pitch used [m].
        filled_invalid_nodes: Invalid grid nodes inside the aperture filled from neighbours.
        clear_aperture_radius_m: [m].
        removed_terms: Fitted coefficient of each removed term (piston [m], tilt [m/m],
            power [m at the edge]).
        initial_rms_m, initial_pv_m: The error to remove [m].
        residual_rms_m, residual_pv_m: Predicted from the delivered servo samples and the
            simulated contact force, piston removed [m].
        reduction_factor: initial_rms_m / residual_rms_m [-].
        ideal_residual_rms_m, ideal_residual_pv_m: What the (first) dwell map itself predicts [m].
        extra_removal_m: Mean delivered removal beyond bringing every point to the lowest [m].
        process_time_s: The polishing segment's delivered duration [s].
        asked_process_time_s: The dwell map's total, sum tau h^2 [s].
        min_dwell_s_per_m2, max_dwell_s_per_m2: The dwell bounds the pitch and feeds give [s/m^2].
        force_N: The contact force the dwell was solved for [N].
        pitch_m: The path's pitch [m].
        tif_source: "preston" or the measured TIF file.
        feed: The feed statistics.
        delivered_dwell: Delivered against asked dwell.
        solver: The dwell solver.
    """

    measured_surface_file: str
    file_format: str
    file_units: str
    pixel_size_m: float
    filled_invalid_nodes: int
    clear_aperture_radius_m: float
    removed_terms: Mapping[str, float]
    initial_rms_m: float
    initial_pv_m: float
    residual_rms_m: float
    residual_pv_m: float
    reduction_factor: float | None
    ideal_residual_rms_m: float
    ideal_residual_pv_m: float
    extra_removal_m: float
    process_time_s: float
    asked_process_time_s: float
    min_dwell_s_per_m2: float
    max_dwell_s_per_m2: float | None
    force_N: float
    pitch_m: float
    tif_source: str
    feed: FeedStatistics | None
    delivered_dwell: DeliveredDwellReport | None
    solver: DwellSolverReport


def _feed(feed: FeedProfile, slowed: float, bounds: tuple[float, float]) -> FeedStatistics:
    return FeedStatistics(
        commanded_mean_m_s=float(np.mean(feed.feed_m_s)),
        commanded_min_m_s=float(np.min(feed.feed_m_s)),
        commanded_max_m_s=float(np.max(feed.feed_m_s)),
        saturated_at_feed_min_fraction=feed.saturated_low_fraction,
        saturated_at_feed_max_fraction=feed.saturated_high_fraction,
        limits_slowed_fraction=slowed,
        feed_min_m_s=bounds[0],
        feed_max_m_s=bounds[1],
    )


def build_figuring_report(
    surface: PlacedSurface,
    solution: DwellSolution,
    prediction: FiguringPrediction,
    *,
    clear_aperture_radius_m: float,
    pitch_m: float,
    tif_source: str,
    plan: FiguringPlan | None = None,
    feed_bounds_m_s: tuple[float, float] | None = None,
    process_time_s: float | None = None,
    smoothing_cutoff_fraction: float = CUTOFF_FRACTION,
) -> FiguringReport:
    """The `figuring` figures; `plan` (a job's) adds the feed and delivered-dwell figures."""
    solutions = [solution]
    feed = delivered = None
    if plan is not None:
        solutions = list(plan.solved)
        last = plan.corrected_pass or plan.first_pass
        feed = _feed(plan.feed, last.slowed_path_fraction, feed_bounds_m_s or (0.0, 0.0))
        delivered = DeliveredDwellReport(
            first_pass=plan.first_pass,
            corrected_pass=plan.corrected_pass,
            correction=plan.correction,
        )
    first = solutions[0]
    residual = prediction.residual_rms_m
    return FiguringReport(
        measured_surface_file=surface.raw.source,
        file_format=surface.raw.file_format,
        file_units=surface.raw.file_units,
        pixel_size_m=surface.pixel_size_m,
        filled_invalid_nodes=surface.filled_nodes,
        clear_aperture_radius_m=clear_aperture_radius_m,
        removed_terms=dict(surface.removed_terms),
        initial_rms_m=prediction.initial_rms_m,
        initial_pv_m=prediction.initial_pv_m,
        residual_rms_m=residual,
        residual_pv_m=prediction.residual_pv_m,
        reduction_factor=prediction.initial_rms_m / residual if residual > 0 else None,
        ideal_residual_rms_m=first.residual_rms_m,
        ideal_residual_pv_m=first.residual_pv_m,
        extra_removal_m=prediction.extra_removal_m,
        process_time_s=(process_time_s if process_time_s is not None else solution.process_time_s),
        asked_process_time_s=(plan.solution if plan else solution).process_time_s,
        min_dwell_s_per_m2=first.min_dwell_s_per_m2,
        max_dwell_s_per_m2=first.max_dwell_s_per_m2,
        force_N=first.force_N,
        pitch_m=pitch_m,
        tif_source=tif_source,
        feed=feed,
        delivered_dwell=delivered,
        solver=DwellSolverReport(
            method="projected FISTA on FFT convolutions (bounded least squares)",
            iterations=tuple(s.iterations for s in solutions),
            converged=tuple(s.converged for s in solutions),
            time_s=float(sum(s.solve_time_s for s in solutions)),
            smoothing_cutoff_fraction=smoothing_cutoff_fraction,
        ),
    )
