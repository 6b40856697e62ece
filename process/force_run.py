"""`polishplan force SCENARIO.toml`: one force-control scenario, no robot."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from force_control import (
    ForceScenario,
    ForceTrace,
    ScenarioError,
    compute_force_error_statistics,
    compute_safety_figures,
    compute_step_metrics,
    load_scenario,
)
from process.force_csv import write_force_csv
from process.plots import plot_force
from process.report import (
    FinalEstimates,
    ForceRunChecks,
    ForceRunReport,
    StepReport,
    write_report,
)
from process.staged_output import StagedOutput

__all__ = [
    "ForceRunResult",
    "check_scenario_windows",
    "run_force_scenario",
    "summarize_force_trace",
]


@dataclass(frozen=True)
class ForceRunResult:
    """What a force run produced: the trace and the report."""

    trace: ForceTrace
    report: ForceRunReport

    @property
    def passed(self) -> bool:
        """True when the contact force never exceeded the safety limit."""
        return self.report.checks.force_within_limit


def summarize_force_trace(
    scenario: ForceScenario, trace: ForceTrace, runtime_s: dict[str, float] | None = None
) -> ForceRunReport:
    """The report figures of a force run (statistics in contact, per declared step)."""
    limit = scenario.controller.force_limit_N
    contact = trace.f_contact_N > 0.0
    stats = compute_force_error_statistics(
        trace.f_contact_N[contact],
        trace.f_desired_N[contact],
        scenario.controller.dt_s,
        force_limit_N=limit,
    )
    steps = tuple(
        StepReport(
            t_s=step.t_s,
            from_N=step.from_N,
            to_N=step.to_N,
            band_N=step.band_N,
            metrics=compute_step_metrics(
                trace.t_s,
                trace.f_contact_N,
                step.t_s,
                step.from_N,
                step.to_N,
                t_end_s=step.end_s,
                band_N=step.band_N,
            ),
        )
        for step in scenario.steps
    )
    safety = compute_safety_figures(
        trace.f_contact_N,
        trace.k_e_hat_N_per_m,
        trace.k_e_true_N_per_m,
        scenario.controller.dt_s,
        limit,
    )
    warnings = []
    reach = scenario.controller.stroke_m - float(np.min(trace.y_e_true_m))
    needed = float(np.max(trace.f_desired_N / trace.k_e_true_N_per_m))
    if needed > reach:
        warnings.append(
            f"the stroke cannot reach F_d: {needed * 1e3:.1f} mm of compression needed, "
            f"{reach * 1e3:.1f} mm left below the surface"
        )
    return ForceRunReport(
        scenario=scenario.name,
        plant=type(scenario.plant).__name__,
        safety=safety,
        warnings=tuple(warnings),
        source=scenario.source,
        duration_s=scenario.duration_s,
        rate_hz=scenario.controller.rate_hz,
        controller="adaptive" if scenario.controller.adaptive else "impedance",
        force_error_in_contact=stats,
        steps=steps,
        final_estimates=FinalEstimates(
            k_e_hat_N_per_m=float(trace.k_e_hat_N_per_m[-1]), y_e_hat_m=float(trace.y_e_hat_m[-1])
        ),
        checks=ForceRunChecks(
            force_within_limit=bool(stats.peak_force_N <= limit) or not contact.any()
        ),
        runtime_s={"simulation": trace.runtime_s, **(runtime_s or {})},
    )


def check_scenario_windows(scenario: ForceScenario) -> None:
    """Refuse a run or a step whose figures cannot exist, before it is simulated.

    The loader checks each value; these are relations between them that only the run's
    figures need: two samples at least, and each step's window [t_s, min(end_s, duration_s))
    holding two samples of a real step (was numpy's "zero-size array to reduction operation"
    or "no samples in the window [300.0, inf) s", after the whole simulation).

    Raises:
        ScenarioError: Naming the key, the value and the allowed range.
    """
    rate = scenario.controller.rate_hz
    least = 2.0 / rate
    if scenario.duration_s < least:
        raise ScenarioError(
            f"scenario.duration_s = {scenario.duration_s!r}: shorter than two samples at the "
            f"controller's {rate:g} Hz; must be >= {least:g} [s]"
        )
    for i, step in enumerate(scenario.steps):
        end = min(step.end_s, scenario.duration_s)
        if end - step.t_s < least:
            raise ScenarioError(
                f"steps[{i}].t_s = {step.t_s!r}: its window [t_s, min(end_s, "
                f"scenario.duration_s)) = [{step.t_s:g}, {end:g}) s must hold two samples: "
                f"t_s must be in [0, {end - least:g}] [s]"
            )
        if step.from_N == step.to_N:
            raise ScenarioError(
                f"steps[{i}]: from_N = to_N = {step.to_N!r}: must differ (no step to measure) [N]"
            )


def run_force_scenario(path: str | Path, out_dir: str | Path) -> ForceRunResult:
    """Load, simulate, and write force.csv, force.png and report.json into `out_dir`.

    Raises:
        ScenarioError: The scenario file is malformed (nothing is written).
    """
    scenario = load_scenario(path)
    try:
        check_scenario_windows(scenario)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from exc
    start = time.perf_counter()
    trace = scenario.simulate()
    simulated = time.perf_counter() - start
    with StagedOutput(out_dir) as out:
        write_force_csv(out.path("force.csv"), trace)
        plot_force(trace, out.path("force.png"), title=f"{scenario.name}: contact force")
        runtime = {"simulation_wall": simulated, "total": time.perf_counter() - start}
        report = summarize_force_trace(scenario, trace, runtime)
        write_report(out, report)
    return ForceRunResult(trace, report)
