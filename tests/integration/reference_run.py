"""A small fingerprint of a run's outputs, to hold the default job to a stored reference.

`python tests/integration/reference_run.py OUT_DIR` prints the fingerprint of a finished
run (`polishplan run --out OUT_DIR`) as JSON; the stored one is
`tests/integration/data/default_run_reference.json`, taken before the schema refactoring and
retaken from branch h10-force's own run when its force loop (supervisor, nonlinear cylinder by
default) was merged: the merged branch's report and CSV files equalled h10-force's exactly;
retaken on branch s4-force (valve compensation, 10 s hold, friction share in the force loop:
only force figures and force.csv's force columns changed, the trajectory is identical; the
polish's force rms fell from 0.668 to 0.440 N, its peak from 10.76 to 10.19 N); retaken on
branch s5-contact (first contact from the piston, approach secant; again only force figures and
force columns changed: the polish's rms 0.440 -> 0.453 N, from its first 60 ms, where the force
now rests at the impact's 2.2 N for 40 ms before it loads, and reaches 9.9 N 0.1 s sooner; its
steady part is 0.5 % lower; peak 10.19 N; it also took main's new report keys and columns);
retaken in session 6 after the secant rule and anti-windup, v_s's rule behind a moving
setpoint, the lift-off hold and the secant ratio (again only force figures and columns: polish
rms 0.4525 -> 0.4540 N, peak 10.19 N); retaken in session 7 after the inner loop's observer
became a Kalman filter of (y, y', F_p, F_e) (only force figures and columns: polish rms
0.4540 -> 0.4520 N, peak 10.19 -> 10.12 N); retaken in session 8 after Eq. 25's target
floor, v_s's two rules and the secant's stiffness tracker (only force figures and columns:
polish rms 0.4520 -> 0.4515 N, peak 10.12 -> 10.10 N); retaken in session 10 after the quiet
observer gain ran from 1e4 N/m on the friction cylinder: only the retract segment's figures (its
setpoint falls under the quiet gain's 5 N on the 2e4 N/m plate: mean 5.95411 -> 5.95425 N, peak
9.9944 -> 9.9964 N), the final k_e_hat and the removal's last digits; the polish is identical;
retaken in session 11 after the secant's window age, the stiffer jump, v_s's excess gain, the
touch test and the tracked-stiffness raise (only force figures, the removal's last digits and
k_e_hat: polish rms 0.45152 -> 0.45240 N, peak 10.1034 -> 10.1035 N, outside the band 0.280 ->
0.286 s; the trajectory is identical); retaken in session 12 after the inner loop's friction
feedforward, the throw rules and the retreat's secant reading (only force figures, the removal's
last digits and k_e_hat: polish rms 0.45240 -> 0.45175 N, peak 10.1035 N, outside the band
0.286 -> 0.282 s; the trajectory is identical); retaken in session 14 after the law's measured
surface velocity and the supervisor's fade search (only force figures, the removal's last digits
and k_e_hat: polish rms 0.45175 -> 0.45276 N, peak 10.1035 -> 10.1423 N; the trajectory is
identical).
Runtimes, the job's source path and the program's hash (its header names the job file) are
left out; every other number of report.json is kept, with every 5000th trajectory and force row.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

ROW_STRIDE = 5000
SKIP_KEYS = {"runtime_s", "source", "sha256"}


def _numbers(node: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(node, dict):
        for key, value in node.items():
            if key not in SKIP_KEYS:
                _numbers(value, f"{prefix}.{key}" if prefix else key, out)
    else:
        out[prefix] = node


def _rows(path: Path) -> dict[str, list[str]]:
    with path.open(newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        rows = [row for i, row in enumerate(reader) if i % ROW_STRIDE == 0]
    return {name: [row[j] for row in rows] for j, name in enumerate(header)}


def fingerprint(out_dir: str | Path) -> dict[str, Any]:
    """Report figures and sampled table rows of the run in `out_dir`."""
    out = Path(out_dir)
    report: dict[str, Any] = {}
    _numbers(json.loads((out / "report.json").read_text()), "", report)
    return {
        "report": report,
        "trajectory": _rows(out / "trajectory.csv"),
        "force": _rows(out / "force.csv"),
    }


if __name__ == "__main__":
    print(json.dumps(fingerprint(sys.argv[1]), indent=1, allow_nan=False))
