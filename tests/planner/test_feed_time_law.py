"""The feed time law (toppra only where needed) against toppra on the whole path."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from planner import (
    CircleLineCircleParams,
    FlatPlate,
    PlannerLimits,
    SphericalMirror,
    ToolPath,
    build_circle_line_circle,
)
from planner.actuator_path import ActuatorPath
from planner.feed_time_law import compute_feed_time_law
from planner.polishing_planner import _grid, _smoothstep
from planner.time_parameterization import compute_time_law
from robot_description import HybridRobot

ROBOT = HybridRobot()
G = ROBOT.geometry
FEED = 0.020


def _setup(workpiece):
    path = ToolPath(build_circle_line_circle(CircleLineCircleParams()), workpiece)
    limits = PlannerLimits()
    ramp, length = limits.ramp_length_m, path.length

    def cap(s):
        return FEED * np.sqrt(_smoothstep(s / ramp) * _smoothstep((length - s) / ramp))

    return ActuatorPath(ROBOT, path), _grid(0.0, length, limits), cap


# Limit scales: none binding; legs binding on stretches (13 windows on the plate); the
# accelerations binding in the blends; both; and a mirror where the legs bind everywhere.
CASES = [
    ("plate", 1.0, 1.0),
    ("plate", 0.06, 1.0),
    ("plate", 1.0, 0.01),
    ("plate", 0.06, 0.01),
    ("convex", 0.07, 1.0),
]


@pytest.mark.parametrize(("workpiece", "velocity_scale", "acceleration_scale"), CASES)
def test_same_law_as_toppra_on_the_whole_path(
    workpiece: str, velocity_scale: float, acceleration_scale: float
) -> None:
    piece = FlatPlate() if workpiece == "plate" else SphericalMirror(concave=False)
    actuator_path, grid, cap = _setup(piece)
    vlim = G.actuator_velocity_limit * velocity_scale
    alim = G.actuator_acceleration_limit * acceleration_scale
    law, _ = compute_feed_time_law(actuator_path, grid, vlim, alim, FEED, cap)
    whole = compute_time_law(actuator_path, grid, vlim, alim, cap)
    speed = np.interp(grid, law.s_grid, law.sd_grid)
    # toppra's own solution sits up to ~2.5e-7 m/s under the cap where the cap binds.
    np.testing.assert_allclose(speed, whole.sd_grid, rtol=0, atol=1e-6)
    assert law.duration_s == pytest.approx(whole.duration_s, rel=1e-4)
    # Never above the cap, nor above a limit at a grid point of the law.
    assert np.all(law.sd_grid <= cap(law.s_grid) * (1 + 1e-9) + 1e-12)
    d1 = actuator_path(law.s_grid, 1)
    assert np.all(np.abs(d1) * law.sd_grid[:, None] <= vlim * (1 + 1e-6))


def test_no_toppra_where_no_limit_binds() -> None:
    actuator_path, grid, cap = _setup(FlatPlate())
    law, stretches = compute_feed_time_law(
        actuator_path, grid, G.actuator_velocity_limit, G.actuator_acceleration_limit, FEED, cap
    )
    assert stretches == []  # the default path: the cap is the law, ramps included
    np.testing.assert_array_equal(law.s_grid, grid)
    np.testing.assert_allclose(law.sd_grid, cap(grid), rtol=1e-15, atol=0)


def test_a_default_plan_does_not_import_toppra() -> None:
    code = (
        "import sys\n"
        "from planner import CircleLineCircleParams, FlatPlate, ToolPath, "
        "build_circle_line_circle, plan_polishing\n"
        "from robot_description import HybridRobot\n"
        "path = ToolPath(build_circle_line_circle(CircleLineCircleParams()), FlatPlate())\n"
        "plan_polishing(HybridRobot(), path)\n"
        "print('toppra' in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
