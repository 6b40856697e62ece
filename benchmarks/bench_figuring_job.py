"""The whole figuring job (`examples/figuring_plate.toml`, >= 2 h of robot time at 1 kHz), timed.

Runs `polishplan run` on it in this process, with the run's progress shown, and prints the
wall and CPU time, the peak memory (max RSS), the load average before and after, the time
per stage and the figuring figures, beside the issue's targets (<= 90 s, <= 4 GB). The
machine is shared: the load average says how much of the wall time was others'.
Run: `.venv/bin/python benchmarks/bench_figuring_job.py [JOB] [--out DIR]`.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from process.job import load_job
from process.job_run import run_job

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 90.0
TARGET_B = 4e9


def main() -> None:
    argv = sys.argv[1:]
    out = None
    if "--out" in argv:
        at = argv.index("--out")
        out = Path(argv[at + 1])
        del argv[at : at + 2]
    job_file = Path(argv[0]) if argv else ROOT / "examples" / "figuring_plate.toml"
    folder = out or Path(tempfile.mkdtemp(prefix="bench-figuring-"))
    load_before = os.getloadavg()
    wall = time.perf_counter()
    cpu = time.process_time()
    job = load_job(job_file)

    def progress(stage: str) -> None:
        print(f"  {time.perf_counter() - wall:7.1f} s  {stage}", flush=True)

    result = run_job(job, folder / "run", progress)
    wall_s = time.perf_counter() - wall
    cpu_s = time.process_time() - cpu
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    peak_b = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    load_after = os.getloadavg()
    report = result.report
    figuring = report.figuring
    print(
        f"job {job_file.name}: robot time {report.duration_s / 3600:.2f} h, "
        f"{result.plan.trajectory.t_s.size:,} servo samples"
    )
    print(
        f"  wall {wall_s:.1f} s (target {TARGET_S:.0f} s: ratio {wall_s / TARGET_S:.2f}); "
        f"CPU {cpu_s:.1f} s here + {children.ru_utime + children.ru_stime:.1f} s in the "
        "plotting child"
    )
    print(
        f"  peak memory {peak_b / 1e9:.2f} GB (target {TARGET_B / 1e9:.0f} GB: ratio "
        f"{peak_b / TARGET_B:.2f})"
    )
    print(
        f"  load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
        f"(1 min; the machine has {os.cpu_count()} cores)"
    )
    for stage, seconds in report.runtime_s.items():
        print(f"    {stage:<28s} {seconds:8.1f} s")
    if figuring is not None:
        print(
            f"  initial {figuring.initial_rms_m * 1e9:.2f} nm RMS, "
            f"{figuring.initial_pv_m * 1e9:.1f}"
            f" nm PV -> residual {figuring.residual_rms_m * 1e9:.2f} nm RMS, "
            f"{figuring.residual_pv_m * 1e9:.1f} nm PV (factor {figuring.reduction_factor:.1f}; "
            f"the dwell map predicted {figuring.ideal_residual_rms_m * 1e9:.2f} nm)"
        )
        delivered = figuring.delivered_dwell
        if delivered is not None:
            print(f"  correction: {delivered.correction}")
    print(f"  outputs in {folder / 'run'}")


if __name__ == "__main__":
    main()
