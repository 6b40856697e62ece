"""Reproduce the paper's force-control simulations (Fig. 6-9, 11, 12) and our targets.

Each figure: a PNG and a CSV (one column of contact force per curve) in --out, and one row
per curve in `paper_figures.md` / the printed table: the paper's statement next to our
figures, all computed by `force_control.compute_step_metrics` (definitions in its docstring).

Run: `.venv/bin/python examples/paper_figures.py --out out/paper_figures`.
"""

from __future__ import annotations

import argparse
import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from force_control import (
    ForceTrace,
    compute_steady_state_force,
    compute_step_metrics,
    parse_scenario,
)
from process.plots import plot_force_comparison
from process.staged_output import StagedOutput

HERE = Path(__file__).parent / "force"


@dataclass(frozen=True)
class Figure:
    """One figure: a base scenario, the key varied, its values, and what the paper says."""

    name: str
    base: str
    key: tuple[str, ...]
    values: tuple[float, ...]
    label: str
    paper: str


FIGURES = (
    Figure(
        "fig06",
        "paper_fig06_08.toml",
        ("controller", "impedance", "mass"),
        (5.0, 10.0, 20.0, 40.0),
        "m_d = {:g}",
        "less m_d: faster, smaller impact, steadier",
    ),
    Figure(
        "fig07",
        "paper_fig06_08.toml",
        ("controller", "impedance", "damping"),
        (250.0, 500.0, 1000.0, 2000.0),
        "b_d = {:g}",
        "more b_d: less overshoot, then slower; no steady-state error",
    ),
    Figure(
        "fig08",
        "paper_fig06_08.toml",
        ("controller", "impedance", "stiffness"),
        (1.0, 1000.0, 3000.0, 6000.0),
        "k_d = {:g}",
        "steady-state error grows with k_d",
    ),
    Figure(
        "fig09",
        "paper_fig09.toml",
        ("controller", "impedance", "target_position_m"),
        (0.015, 0.02, 0.025, 0.03),
        "y_d = {:g} m",
        "F_ss = k_eq (y_d - y_e) (Eq. 23)",
    ),
    Figure(
        "fig11a",
        "paper_fig11a.toml",
        ("environment", "stiffness_N_per_m"),
        (1000.0, 2000.0, 3000.0),
        "k_e = {:g}",
        "ordinary: error at steady state, depends on k_eq",
    ),
    Figure(
        "fig11b",
        "paper_fig11b.toml",
        ("environment", "stiffness_N_per_m"),
        (1000.0, 2000.0, 3000.0),
        "k_e = {:g}",
        "adaptive: tracks 30 N; faster, more overshoot as k_e grows",
    ),
    Figure("fig12", "paper_fig12.toml", (), (math.nan,), "adaptive", "tracks 10/30/20 N steps"),
    Figure(
        "ours_step",
        "step_10_30.toml",
        (),
        (math.nan,),
        "default controller",
        "experiment (Fig. 14): rise ~0.2 s, settling ~2 s",
    ),
    Figure(
        "ours_board_to_aluminium",
        "board_to_aluminium.toml",
        (),
        (math.nan,),
        "default controller",
        "experiment (Fig. 15): back to steady state in 1.5 s, +-1 N",
    ),
)


def _scenario(figure: Figure, value: float) -> Any:
    path = HERE / figure.base
    with path.open("rb") as stream:
        data = tomllib.load(stream)
    data = copy.deepcopy(data)
    if figure.key:
        table = data
        for part in figure.key[:-1]:
            table = table.setdefault(part, {})
        table[figure.key[-1]] = value
    return parse_scenario(data, str(path))


def _expected(scenario: Any, value: float) -> float | None:
    """The closed-form steady state of an ordinary impedance run, None for the adaptive."""
    config = scenario.controller
    if config.adaptive is not None:
        return None
    imp = config.impedance
    k_e = float(scenario.environment.stiffness.values[0])
    y_e = float(scenario.environment.position.values[0])
    f_d = float(scenario.setpoint.values[-1])
    return compute_steady_state_force(imp.law, imp.stiffness, k_e, imp.target_position_m, y_e, f_d)


def _rows(figure: Figure, label: str, scenario: Any, trace: ForceTrace) -> list[dict[str, Any]]:
    """One row per declared step; else the response from t = 0, or from the last re-contact."""
    expected = _expected(scenario, 0.0)
    windows = [(s.t_s, s.from_N, s.to_N, s.end_s) for s in scenario.steps]
    if not windows:
        f = trace.f_contact_N
        lifted = np.flatnonzero((f[:-1] > 0.0) & (f[1:] == 0.0))
        start = 0.0
        if lifted.size:
            again = np.flatnonzero((np.arange(f.size) > lifted[-1]) & (f > 0.0))
            start = float(trace.t_s[again[0]]) if again.size else 0.0
        final = expected if expected is not None else float(trace.f_desired_N[-1])
        windows = [(start, 0.0, final, math.inf)]
    rows = []
    for t_step, before, after, end in windows:
        m = compute_step_metrics(trace.t_s, trace.f_contact_N, t_step, before, after, t_end_s=end)
        window = (trace.t_s >= t_step) & (trace.t_s < end)
        settled = float(np.mean(trace.f_contact_N[window][-500:]))
        name = label if len(windows) == 1 else f"{label}, {before:g} -> {after:g} N"
        if t_step > 0 and not scenario.steps:
            name = f"{label}, from re-contact at {t_step:.2f} s"
        rows.append(
            {
                "figure": figure.name,
                "curve": name,
                "paper": figure.paper,
                "rise_s": m.rise_time_s,
                "overshoot_pct": m.overshoot_percent,
                "settling_s": m.settling_time_s,
                "final_N": settled,
                "formula_N": expected,
                "error_vs_desired_N": settled - float(trace.f_desired_N[window][-1]),
            }
        )
    return rows


def _format(rows: list[dict[str, Any]]) -> str:
    head = (
        "| figure | curve | the paper says | rise 10-90 % [s] | overshoot [%] | "
        "settling ±0.5 N [s] | final force [N] | closed form [N] | final − F_d [N] |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        formula = "—" if r["formula_N"] is None else f"{r['formula_N']:.3f}"
        lines.append(
            f"| {r['figure']} | {r['curve']} | {r['paper']} | {r['rise_s']:.3f} | "
            f"{r['overshoot_pct']:.1f} | {r['settling_s']:.2f} | {r['final_N']:.3f} | "
            f"{formula} | {r['error_vs_desired_N']:+.3f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    """Run every figure; returns the table rows."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/paper_figures"))
    parser.add_argument("--only", nargs="*", help="figure names to run (default: all)")
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    with StagedOutput(args.out) as out:
        for figure in FIGURES:
            if args.only and figure.name not in args.only:
                continue
            traces, labels = [], []
            for value in figure.values:
                scenario = _scenario(figure, value)
                label = figure.label.format(value) if figure.key else figure.label
                trace = scenario.simulate()
                traces.append(trace)
                labels.append(label)
                rows.extend(_rows(figure, label, scenario, trace))
            plot_force_comparison(
                traces,
                labels,
                out.path(f"{figure.name}.png"),
                title=f"{figure.name}: {figure.paper}",
            )
            table = np.column_stack([traces[0].t_s] + [t.f_contact_N for t in traces])
            header = "t_s," + ",".join(f"f_contact_N[{label}]" for label in labels)
            np.savetxt(
                out.path(f"{figure.name}.csv"),
                table,
                delimiter=",",
                header=header,
                comments="",
                fmt="%.6g",
            )
            print(f"{figure.name}: {len(traces)} curve(s)", flush=True)
        out.write_text("paper_figures.md", _format(rows))
    print(_format(rows))
    return rows


if __name__ == "__main__":
    main()
