"""Kinematics speed, measured side by side in one run (issue 2's benchmark).

Prints microseconds per pose for: the vectorised closed-form IK on a 10 000-pose path, the same
IK called pose by pose, pinocchio's generic iterative IK (CLIK, damped least squares on the
frame Jacobian) for the same poses, and the vectorised Newton FK from the actuators.
Run: `.venv/bin/python benchmarks/bench_kinematics.py`.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from robot_description import HybridRobot

N_POSES = 10_000
N_CLIK = 300  # CLIK is slow: time it on the first poses and report per pose
REPEATS = 5


def _paper_path(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Circle 150 mm, line, circle 100 mm on the plate (tool vertical), n poses."""
    s = np.linspace(0.0, 1.0, n)
    length = 2 * np.pi * 0.15 + 0.05 + 2 * np.pi * 0.10
    d = s * length
    tip = np.zeros((n, 3))
    outer = d < 2 * np.pi * 0.15
    line = (~outer) & (d < 2 * np.pi * 0.15 + 0.05)
    inner = ~(outer | line)
    t = d[outer] / 0.15
    tip[outer, 0], tip[outer, 1] = 0.15 * np.cos(t), 0.15 * np.sin(t)
    tip[line, 0] = 0.15 - (d[line] - 2 * np.pi * 0.15)
    t = (d[inner] - 2 * np.pi * 0.15 - 0.05) / 0.10
    tip[inner, 0], tip[inner, 1] = 0.10 * np.cos(t), 0.10 * np.sin(t)
    return tip, np.tile([0.0, 0.0, -1.0], (n, 1))


def _best(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _clik(robot: HybridRobot, tip: np.ndarray, axis: np.ndarray) -> np.ndarray:
    model, data, frame = robot.model, robot.data, robot.tool_frame_id
    q = np.array([0.0, 0.0, 0.8, 0.0, 0.0])
    out = np.empty((tip.shape[0], 5))
    for i in range(tip.shape[0]):
        for _ in range(100):
            pin.framesForwardKinematics(model, data, q)
            placement = data.oMf[frame]
            error = np.concatenate(
                [tip[i] - placement.translation, np.cross(placement.rotation[:, 2], axis[i])]
            )
            if np.linalg.norm(error) < 1e-12:
                break
            jac = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
            q = q + np.linalg.solve(jac.T @ jac + 1e-12 * np.eye(5), jac.T @ error)
        out[i] = q
    return out


def main() -> None:
    robot = HybridRobot()
    tip, axis = _paper_path(N_POSES)
    vectorised = _best(lambda: robot.compute_inverse_kinematics(tip, axis))
    loop = _best(
        lambda: [robot.compute_inverse_kinematics(tip[i], axis[i]) for i in range(N_POSES)], 1
    )
    clik_q = _clik(robot, tip[:N_CLIK], axis[:N_CLIK])
    clik = _best(lambda: _clik(robot, tip[:N_CLIK], axis[:N_CLIK]), 1)
    solution = robot.compute_inverse_kinematics(tip, axis)
    np.testing.assert_allclose(clik_q, solution.q[:N_CLIK], atol=1e-8)
    fk = _best(lambda: robot.compute_joints_from_actuators(solution.actuators))
    fk_warm = _best(lambda: robot.compute_joints_from_actuators(solution.actuators, solution.q))

    per_pose = {
        "vectorised closed-form IK": vectorised / N_POSES,
        "closed-form IK, one call per pose": loop / N_POSES,
        "pinocchio CLIK (generic iterative)": clik / N_CLIK,
        "FK from actuators (vectorised Newton)": fk / N_POSES,
        "FK from actuators, warm start": fk_warm / N_POSES,
    }
    print(f"kinematics benchmark, {N_POSES} poses of the paper's plate path")
    for name, seconds in per_pose.items():
        print(f"  {name:<40s} {seconds * 1e6:10.3f} us/pose")
    base = per_pose["vectorised closed-form IK"]
    clik_ratio = per_pose["pinocchio CLIK (generic iterative)"] / base
    loop_ratio = per_pose["closed-form IK, one call per pose"] / base
    print(f"  ratio CLIK / vectorised IK            {clik_ratio:10.0f}x")
    print(f"  ratio per-pose loop / vectorised IK   {loop_ratio:10.0f}x")
    print("  targets: vectorised IK <= 1 us/pose, >= 100x CLIK; FK from actuators <= 20 us/pose")


if __name__ == "__main__":
    main()
