"""The runs' figures as typed results, and report.json written from them (here only).

`write_report` turns a report (frozen dataclasses, NamedTuples, mappings of them) into JSON:
field names are the keys. Nothing else writes report.json. A figure that cannot exist (NaN:
the force statistics of a segment without contact, the rise time of a step never completed)
is written as `null` with its reason in `null_reasons` beside it (`with_nulls`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from force_control import ForceErrorStatistics, SafetyFigures, StepMetrics
from planner import PlanReport
from process.figuring.report import FiguringReport
from process.motion_program import ProgramExport
from process.report_values import with_nulls
from process.staged_output import StagedOutput

__all__ = [
    "FinalEstimates",
    "ForceErrorEffect",
    "ForceReport",
    "ForceRunChecks",
    "ForceRunReport",
    "JobReport",
    "ProgramReport",
    "RemovalReport",
    "RunChecks",
    "SegmentForceReport",
    "SegmentTimeStatistics",
    "StepReport",
    "TifReport",
    "build_program_report",
    "to_plain",
    "write_report",
]


def to_plain(value: Any) -> Any:
    """A report as JSON-ready dicts, lists and numbers (field names are the keys)."""
    if hasattr(value, "to_plain"):
        return to_plain(value.to_plain())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple) and hasattr(value, "_asdict"):
        return {k: to_plain(v) for k, v in value._asdict().items()}
    if isinstance(value, Mapping):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_report(out: StagedOutput, report: JobReport | ForceRunReport) -> None:
    """Stage report.json of a run."""
    out.write_json("report.json", to_plain(report))


@dataclass(frozen=True, kw_only=True)
class SegmentForceReport:
    """The force error over one segment's samples (in contact, or all of polish).

    Attributes:
        segment: The segment's name (for the reason of a figure that does not exist).
        statistics: The force error's figures (NaN where the tool is not in contact).
        samples: How many samples the figures cover.
    """

    segment: str
    statistics: ForceErrorStatistics
    samples: int

    def to_plain(self) -> dict[str, Any]:
        """The statistics' figures and the sample count, side by side (NaN as null)."""
        return with_nulls(
            {**self.statistics._asdict(), "samples": self.samples},
            {},
            f"the tool is not in contact during the {self.segment}",
        )


@dataclass(frozen=True, kw_only=True)
class ForceReport:
    """The force loop along the job.

    Attributes:
        per_segment: Force error per segment (approach, polish, retract).
        peak_N: Largest contact force [N].
        force_limit_N: The controller's safety limit [N].
        safety_margin_N: Limit less peak [N].
        first_contact_s: When the pad first touched (None: never) [s].
        plant: The simulated cylinder's class ("LinearPlant", "NonlinearPlantParams").
        safety: Peak force, time above the limit, k_e_hat's final value and error.
    """

    per_segment: Mapping[str, SegmentForceReport]
    peak_N: float
    force_limit_N: float
    safety_margin_N: float
    first_contact_s: float | None
    plant: str
    safety: SafetyFigures


@dataclass(frozen=True, kw_only=True)
class RunChecks:
    """The checks a run passes or fails (exit code 1 if one fails).

    `program_within_tolerance` is None when no program was exported (a sweep's figures-only case).
    """

    force_within_limit: bool
    trajectory_within_limits: bool
    program_within_tolerance: bool | None


@dataclass(frozen=True, kw_only=True)
class ForceErrorEffect:
    """How much the force error changes the removal.

    Attributes:
        max_abs_depth_difference_m: Largest |actual - ideal| depth on the grid [m].
        relative_rms_along_path: rms of the difference along the path over the ideal mean [-].
    """

    max_abs_depth_difference_m: float
    relative_rms_along_path: float


@dataclass(frozen=True, kw_only=True)
class TifReport:
    """The tool influence function used (planetary head, Preston).

    Attributes:
        pad_radius_m: Pad radius [m].
        eccentricity_m: Eccentricity [m].
        revolution_rad_s: Revolution speed [rad/s].
        rotation_rad_s: Rotation speed [rad/s].
        preston_m2_per_N: Preston's coefficient [m^2/N].
    """

    pad_radius_m: float
    eccentricity_m: float
    revolution_rad_s: float
    rotation_rad_s: float
    preston_m2_per_N: float


@dataclass(frozen=True, kw_only=True)
class RemovalReport:
    """The predicted removal (simulated force) and the removal at exactly the setpoint.

    Attributes:
        peak_depth_m: Deepest removal on the grid [m].
        mean_depth_along_path_m: Mean depth under the path [m].
        min_depth_along_path_m: Shallowest depth under the path [m].
        max_depth_along_path_m: Deepest depth under the path [m].
        ideal_mean_depth_along_path_m: Mean depth under the path at the desired force [m].
        force_error_effect: What the force error changes.
        tif: The removal function.
        grid_step_m: Spacing of the removal grid [m].
    """

    peak_depth_m: float
    mean_depth_along_path_m: float
    min_depth_along_path_m: float
    max_depth_along_path_m: float
    ideal_mean_depth_along_path_m: float
    force_error_effect: ForceErrorEffect
    tif: TifReport
    grid_step_m: float


@dataclass(frozen=True, kw_only=True)
class SegmentTimeStatistics:
    """The PVT segments' times [ms]."""

    min: float
    median: float
    mean: float
    max: float


@dataclass(frozen=True, kw_only=True)
class ProgramReport:
    """The exported motion program.

    Attributes:
        dialect: The controller dialect ("turbo", "power").
        mode: "program" (PROG buffers) or "rotary" (one stream).
        programs: Its PROG numbers (none in rotary mode).
        lines: Lines of the file.
        pvt_segments: Number of PVT move segments.
        segment_time_ms: The segments' times (None: no segment) [ms].
        max_tip_deviation_m: Largest tip deviation of the PVT cubics from the plan [m].
        sha256: Hash of the program's other lines (the header states it).
    """

    dialect: str
    mode: str
    programs: tuple[int, ...]
    lines: int
    pvt_segments: int
    segment_time_ms: SegmentTimeStatistics | None
    max_tip_deviation_m: float
    sha256: str


def build_program_report(export: ProgramExport) -> ProgramReport:
    """The figures of an exported program."""
    times = np.asarray(export.segment_times_ms, dtype=float)
    stats = (
        SegmentTimeStatistics(
            min=float(np.min(times)),
            median=float(np.median(times)),
            mean=float(np.mean(times)),
            max=float(np.max(times)),
        )
        if times.size
        else None
    )
    return ProgramReport(
        dialect=export.dialect,
        mode=export.mode,
        programs=tuple(export.programs),
        lines=export.lines,
        pvt_segments=export.segments,
        segment_time_ms=stats,
        max_tip_deviation_m=export.max_tip_deviation_m,
        sha256=export.body_sha256,
    )


@dataclass(frozen=True, kw_only=True)
class JobReport:
    """report.json of `polishplan run`.

    Attributes:
        job: The job's name.
        source: The job file.
        workpiece: The workpiece's name.
        path_length_m: Tool path length [m].
        duration_s: Trajectory length [s].
        planner: The planner's figures.
        force: The force loop's figures.
        checks: What passed.
        removal: The removal prediction.
        program: The motion program (None: not exported, a sweep's figures-only case).
        runtime_s: Time per stage [s].
        figuring: The figuring figures (None: the job has no `[figuring]`).
    """

    job: str
    source: str
    workpiece: str
    path_length_m: float
    duration_s: float
    planner: PlanReport
    force: ForceReport
    checks: RunChecks
    removal: RemovalReport
    program: ProgramReport | None
    runtime_s: Mapping[str, float]
    figuring: FiguringReport | None = None


@dataclass(frozen=True, kw_only=True)
class StepReport:
    """A declared setpoint step and what the force did.

    Attributes:
        t_s: When the step starts [s].
        from_N: Force before it [N].
        to_N: Force after it [N].
        band_N: The settling band (for the reason of a settling time that does not exist) [N].
        metrics: Rise time, overshoot, settling time (NaN where the force never got there).
    """

    t_s: float
    from_N: float
    to_N: float
    band_N: float
    metrics: StepMetrics

    def to_plain(self) -> dict[str, Any]:
        """The step and its figures side by side (NaN as null)."""
        return with_nulls(
            {"t_s": self.t_s, "from_N": self.from_N, "to_N": self.to_N, **self.metrics._asdict()},
            {
                "rise_time_s": "the force never went from 10 % to 90 % of the step",
                "settling_time_s": f"the force never stayed within ±{self.band_N:g} N",
            },
            "the step's window holds no such figure",
        )


@dataclass(frozen=True, kw_only=True)
class FinalEstimates:
    """The adaptive estimator's last values: k_e_hat [N/m] and y_e_hat [m]."""

    k_e_hat_N_per_m: float
    y_e_hat_m: float


@dataclass(frozen=True, kw_only=True)
class ForceRunChecks:
    """The check of a force run: the contact force stayed within the safety limit."""

    force_within_limit: bool


@dataclass(frozen=True, kw_only=True)
class ForceRunReport:
    """report.json of `polishplan force`.

    Attributes:
        scenario: The scenario's name.
        plant: The simulated cylinder's class ("LinearPlant", "NonlinearPlantParams").
        safety: Peak force, time above the limit, k_e_hat's final value and error.
        warnings: What the scenario cannot do (e.g. the stroke cannot reach F_d).
        source: The scenario file.
        duration_s: Simulated time [s].
        rate_hz: Controller rate [Hz].
        controller: "adaptive" or "impedance".
        force_error_in_contact: Force error over the samples in contact.
        steps: The declared steps' figures.
        final_estimates: The estimator's last values.
        checks: What passed.
        runtime_s: Time per stage [s].
    """

    scenario: str
    plant: str
    safety: SafetyFigures
    warnings: tuple[str, ...]
    source: str
    duration_s: float
    rate_hz: float
    controller: str
    force_error_in_contact: ForceErrorStatistics
    steps: tuple[StepReport, ...]
    final_estimates: FinalEstimates
    checks: ForceRunChecks
    runtime_s: Mapping[str, float]

    def to_plain(self) -> dict[str, Any]:
        """The fields by name; the force error's figures NaN as null (no contact at all)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["force_error_in_contact"] = with_nulls(
            self.force_error_in_contact._asdict(), {}, "the tool never touched the surface"
        )
        return fields
