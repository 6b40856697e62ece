"""Jerk-limited rest-to-rest moves by ruckig: the only module that imports ruckig.

ruckig's community edition computes intermediate waypoints in a cloud service: we never pass
`intermediate_positions`. It also ignores position limits: the planner checks them on every
servo sample (`planner.verification`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import InputParameter, Result, Ruckig, Trajectory

from planner.exceptions import JerkLimitedMotionError

__all__ = ["JerkLimitedMotion", "compute_jerk_limited_motion"]

FloatArray = NDArray[np.float64]


class JerkLimitedMotion:
    """A time-synchronised move of several axes from rest to rest."""

    def __init__(self, trajectory: Trajectory, dof: int) -> None:
        self._trajectory = trajectory
        self.dof = dof
        self.duration_s = float(trajectory.duration)
        # Each axis's profile: seven phases of constant jerk (durations t, jerks j, and the
        # state a, v, p at each phase's start), no brake or pre-acceleration from rest.
        profiles = trajectory.profiles[0]
        self._phases = None
        if all(p.brake.duration == 0.0 and p.accel.duration == 0.0 for p in profiles):
            self._phases = [
                (
                    np.concatenate([[0.0], np.cumsum(p.t)]),
                    np.asarray(p.j, dtype=float),
                    np.asarray(p.a, dtype=float),
                    np.asarray(p.v, dtype=float),
                    np.asarray(p.p, dtype=float),
                )
                for p in profiles
            ]

    def sample(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Positions, velocities, accelerations (N x dof) at times t [s] (clipped to the move).

        Evaluated from ruckig's phases, vectorised (test: equal to ruckig's `at_time`).
        """
        times = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration_s)
        out = np.empty((3, times.size, self.dof))
        if self._phases is None:
            for k, time in enumerate(times):
                p, v, a = self._trajectory.at_time(float(time))
                out[0, k], out[1, k], out[2, k] = p, v, a
            return out[0], out[1], out[2]
        for axis, (starts, j, a, v, p) in enumerate(self._phases):
            k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, j.size - 1)
            tau = np.minimum(times - starts[k], starts[k + 1] - starts[k])
            jk, ak, vk = j[k], a[k], v[k]
            out[0, :, axis] = p[k] + tau * (vk + tau * (ak / 2 + tau * jk / 6))
            out[1, :, axis] = vk + tau * (ak + tau * jk / 2)
            out[2, :, axis] = ak + tau * jk
        return out[0], out[1], out[2]


def compute_jerk_limited_motion(
    start: ArrayLike,
    goal: ArrayLike,
    max_velocity: ArrayLike,
    max_acceleration: ArrayLike,
    max_jerk: ArrayLike,
) -> JerkLimitedMotion:
    """The time-optimal jerk-limited move from rest at `start` to rest at `goal`.

    Raises:
        JerkLimitedMotionError: ruckig rejected the input or found no profile.
    """
    start, goal = np.atleast_1d(start).astype(float), np.atleast_1d(goal).astype(float)
    dof = start.size
    inp = InputParameter(dof)
    inp.current_position = start.tolist()
    inp.current_velocity = [0.0] * dof
    inp.current_acceleration = [0.0] * dof
    inp.target_position = goal.tolist()
    inp.target_velocity = [0.0] * dof
    inp.target_acceleration = [0.0] * dof
    for name, value in (
        ("max_velocity", max_velocity),
        ("max_acceleration", max_acceleration),
        ("max_jerk", max_jerk),
    ):
        limits = np.broadcast_to(np.asarray(value, dtype=float), (dof,))
        if not np.all(np.isfinite(limits) & (limits > 0.0)):
            raise JerkLimitedMotionError(f"{name} = {limits.tolist()}: must be > 0 and finite")
        setattr(inp, name, limits.tolist())
    trajectory = Trajectory(dof)
    try:
        result = Ruckig(dof).calculate(inp, trajectory)
    except RuntimeError as exc:
        raise JerkLimitedMotionError(f"ruckig failed: {exc}") from exc
    if result not in (Result.Working, Result.Finished):
        raise JerkLimitedMotionError(f"ruckig could not plan the move: {result}")
    return JerkLimitedMotion(trajectory, dof)
