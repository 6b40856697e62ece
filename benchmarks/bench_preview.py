"""Preview speed and size (issue 6's benchmark): build and write preview.html.

For the default job and a longer one (passes given on the command line, default 1 and 10):
the scene build, the page write, the file size. The long job's path is decimated to
`MAX_PATH_VERTICES` vertices and its animation to `MAX_FRAMES` frames, so the page stays small.
Run: `.venv/bin/python benchmarks/bench_preview.py [passes ...]`.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import tomllib

from process.job import DEFAULT_JOB_PATH, parse_job
from process.job_run import run_job
from process.visualization import build_preview_scene, write_preview_html
from robot_description import HybridRobot


def main(passes: list[int]) -> None:
    with DEFAULT_JOB_PATH.open("rb") as stream:
        data = tomllib.load(stream)
    robot = HybridRobot()
    print("preview benchmark (examples/aluminium_plate.toml)")
    for n in passes:
        data["path"]["passes"] = n
        data.setdefault("export", {})["lines_per_program"] = 50000 * n
        job = parse_job(data, str(DEFAULT_JOB_PATH), DEFAULT_JOB_PATH.parent)
        with tempfile.TemporaryDirectory() as out:
            result = run_job(job, out)
            tr, trace = result.plan.trajectory, result.trace
            start = time.perf_counter()
            scene = build_preview_scene(
                robot, tr, trace.f_contact_N, trace.f_desired_N, job.workpiece
            )
            built = time.perf_counter() - start
            page = os.path.join(out, "bench.html")
            start = time.perf_counter()
            write_preview_html(scene, page)
            written = time.perf_counter() - start
            size = os.path.getsize(page) / 1e6
        print(
            f"  {n:3d} pass(es), {tr.t_s.size:8d} samples: build {built:.2f} s, write "
            f"{written:.2f} s, total {built + written:.2f} s, {size:.2f} MB, "
            f"{scene.path_positions.shape[0]} path vertices"
        )
    print("  target: <= 1 s for the default job, file <= 5 MB")


if __name__ == "__main__":
    main([int(x) for x in sys.argv[1:]] or [1, 10])
