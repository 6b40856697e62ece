"""The README's force table: every situation of issue 10, worst of 5 noise seeds, both plants.

Each row is one case of `force_control.situations` (scenario tables in the project's schema, 0.1 N
rms noise), simulated on the linear (stated) and the nonlinear cylinder; each figure is the worst
over the seeds, a `!` marks a figure outside its bound.
Run: `.venv/bin/python examples/force_table.py [--seeds 5] [--out force_table.md]
[--position-noise-m 3e-7]` (the last adds noise to the piston position the controller reads).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from force_control.situations import build_cases, evaluate

PLANTS = {"stated": "linear", "nonlinear": "nonlinear"}


def _figures(targets: list) -> str:
    return "; ".join(
        f"{t.name} {t.value:.3g}{'' if t.met else ' !'} ({'≤' if t.upper else '≥'} {t.bound:g})"
        for t in targets
    )


def main(argv: list[str] | None = None) -> list[str]:
    """Print (and write, with --out) the table as Markdown rows."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--only", default="", help="only situations whose name contains this")
    parser.add_argument(
        "--position-noise-m",
        type=float,
        default=0.0,
        help="noise on the piston position the controller reads [m] (default: exact)",
    )
    args = parser.parse_args(argv)
    rows = ["| situation | case | plant | worst of seeds (bound) |", "|---|---|---|---|"]
    cases = [c for c in build_cases() if args.only in c.situation]
    # (situation, target, bound, plant) -> [worst value, upper, cases missing it, cases]
    summary: dict[tuple[str, str, float, str], list] = {}
    for case in cases:
        for plant, label in PLANTS.items():
            targets = evaluate(case, plant, range(args.seeds), args.position_noise_m)
            rows.append(f"| {case.situation} | {case.name} | {label} | {_figures(targets)} |")
            print(rows[-1], flush=True)
            for t in targets:
                entry = summary.setdefault(
                    (case.situation, t.name, t.bound, label), [t.value, t.upper, 0, 0]
                )
                worse = t.value > entry[0] if t.upper else t.value < entry[0]
                entry[0] = t.value if worse else entry[0]
                entry[2] += not t.met
                entry[3] += 1
    short = [
        "| situation | target | bound | linear: worst, cases missing "
        "| nonlinear: worst, cases missing |",
        "|---|---|---|---|---|",
    ]
    for situation, name, bound in dict.fromkeys(k[:3] for k in summary):
        cells = []
        for label in PLANTS.values():
            worst, upper, missing, total = summary[(situation, name, bound, label)]
            cells.append(f"{worst:.3g}, {missing}/{total}")
        sign = "≤" if upper else "≥"
        short.append(f"| {situation} | {name} | {sign} {bound:g} | {cells[0]} | {cells[1]} |")
    print("\n".join(short))
    if args.out is not None:
        args.out.write_text("\n".join(short) + "\n\n" + "\n".join(rows) + "\n")
    return short + rows


if __name__ == "__main__":
    main()
