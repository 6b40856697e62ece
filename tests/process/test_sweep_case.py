"""One sweep case run in this process (what a worker runs): shared plan, statuses, figures."""

from __future__ import annotations

import json
from pathlib import Path

from process import removal
from process.sweep_case import CaseTask, extract_figures, plan_case, run_case
from process.sweep_file import Sweep, SweepCase, load_sweep

SHORT_JOB = """
[path]
outer_radius_m = 0.050
inner_radius_m = 0.035
blend_radius_m = 0.003
[planner]
feed_m_s = 0.040
[force]
force_N = 10.0
[force.controller]
force_limit_N = {limit}
"""


def _sweep(tmp_path: Path, limit: float, values: str) -> Path:
    (tmp_path / "job.toml").write_text(SHORT_JOB.format(limit=limit))
    path = tmp_path / "sweep.toml"
    path.write_text(f'[sweep]\njob = "job.toml"\n[parameters]\n{values}\n')
    return path


def _task(sweep: Sweep, case: SweepCase) -> CaseTask:
    return CaseTask(case.index, case.case_hash, case.values, case.data, str(sweep.job_path), None)


def test_a_shared_plan_gives_the_figures_of_a_case_planned_alone(tmp_path: Path) -> None:
    sweep = load_sweep(
        _sweep(tmp_path, 50.0, '"surface.stiffness_N_per_m" = { grid = [2000.0, 60000.0] }')
    )
    shared = plan_case(sweep.cases[0].data, str(sweep.job_path))
    assert shared.error is None
    results = []
    removal._SHARED_MAPS.clear()
    for case in sweep.cases:
        kept = list(removal._SHARED_MAPS)
        alone = run_case(_task(sweep, case))
        assert list(removal._SHARED_MAPS) == kept  # a job planned alone has nothing to share
        with_shared = run_case(_task(sweep, case), shared)
        assert len(removal._SHARED_MAPS) == 1  # both cases' ideal removal: one map
        assert alone.status == with_shared.status == "ok"
        assert with_shared.shared_plan and not alone.shared_plan
        assert alone.figures == with_shared.figures
        results.append(with_shared)
    soft, stiff = (r.figures["force.polish.rms_N"] for r in results)
    assert soft != stiff
    json.dumps([r.to_json() for r in results], allow_nan=False)  # strict JSON


def test_check_failed_and_failed_cases_are_results_not_exceptions(tmp_path: Path) -> None:
    # A very stiff surface 3 mm proud of the plan: the supervisor's fast approach (down to 1 mm
    # above the planned surface) meets it early, and the impact beats a 15 N limit.
    sweep = load_sweep(
        _sweep(
            tmp_path,
            15.0,
            '"surface.stiffness_N_per_m" = { grid = [1.0e6] }\n'
            '"surface.height_offset_m" = { grid = [0.003] }',
        )
    )
    result = run_case(_task(sweep, sweep.cases[0]))
    assert result.status == "check_failed"
    assert result.error == "checks failed: force_within_limit"
    assert result.figures["force.peak_N"] > 15.0
    assert result.figures["force.safety_margin_N"] < 0
    broken = plan_case({"path": {"outer_radius_m": 0.05, "inner_radius_m": 0.035}}, "x.toml")
    assert broken.plan is None and "blend_radius_m" in broken.error
    failed = run_case(_task(sweep, sweep.cases[0]), broken)
    assert failed.status == "failed" and failed.error.startswith("planning: PathError")
    assert failed.figures == {}
    assert (
        extract_figures(
            {
                "force": {"per_segment": {}, "peak_N": float("nan"), "safety_margin_N": 1.0},
                "removal": {},
            }
        )["force.peak_N"]
        is None
    )
