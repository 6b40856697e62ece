"""Preview speed and size (issue 6's benchmark): build and write preview.html.

For the default path and longer ones (passes given on the command line, default 1, 10, 100):
plans the path, then times the scene build and the page write and gives the file size. The
contact force is the desired 10 N (the force's values change neither the time nor the size).
Long jobs are decimated to `MAX_PATH_VERTICES` path vertices and `MAX_FRAMES` animation frames.
Run: `.venv/bin/python benchmarks/bench_preview.py [passes ...]`.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np

from planner import (
    CircleLineCircleParams,
    FlatPlate,
    ToolPath,
    build_circle_line_circle,
    plan_polishing,
)
from process.visualization import build_preview_scene, write_preview_html
from robot_description import HybridRobot


def main(passes: list[int]) -> None:
    robot = HybridRobot()
    plate = FlatPlate()
    print("preview benchmark: the aluminium-plate path")
    for n in passes:
        path = ToolPath(build_circle_line_circle(CircleLineCircleParams(passes=n)), plate)
        trajectory = plan_polishing(robot, path).trajectory
        force = np.where(trajectory.mask("polish"), 10.0, 0.0)
        start = time.perf_counter()
        scene = build_preview_scene(robot, trajectory, force, force, plate)
        built = time.perf_counter() - start
        with tempfile.TemporaryDirectory() as out:
            page = os.path.join(out, "preview.html")
            start = time.perf_counter()
            write_preview_html(scene, page)
            written = time.perf_counter() - start
            size = os.path.getsize(page) / 1e6
        print(
            f"  {n:3d} pass(es), {trajectory.t_s.size:8d} samples: build {built:.2f} s, write "
            f"{written:.2f} s, total {built + written:.2f} s, {size:.2f} MB, "
            f"{scene.path_positions.shape[0]} path vertices"
        )
    print("  target: <= 1 s for the default job, file <= 5 MB")


if __name__ == "__main__":
    main([int(x) for x in sys.argv[1:]] or [1, 10, 100])
