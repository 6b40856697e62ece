"""The tool path: a planar path put on a workpiece, parameterised by the tip's 3-D arc length.

The feed is the tool tip's speed along the surface, so the time law's parameter s is the
arc length of the 3-D tip path, not of the planar (u, v) path (they differ by up to 2 % at
the edge of a 1 m sphere). A dense table maps s to the planar arc length; the tool pose at
any s is then evaluated exactly on the analytic surfaces, and by a cubic spline through
dense ray-cast samples on a mesh.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.planar_path import PlanarPath
from planner.workpiece import MeshWorkpiece, Workpiece

__all__ = ["TABLE_STEP_M", "ToolPath", "ToolPoses"]

FloatArray = NDArray[np.float64]
TABLE_STEP_M = 2.5e-4
"""Spacing of the dense arc-length table [m]; chord error on a 1 m sphere ~1e-14 m."""


class ToolPoses(NamedTuple):
    """Tool tip positions (N x 3) [m] and unit tool axes into the surface (N x 3)."""

    tip_position_m: FloatArray
    tool_axis: FloatArray


class ToolPath:
    """`planar` on `workpiece`, with the tool normal to the surface.

    Args:
        planar: The path in the workpiece's (u, v) plane.
        workpiece: The surface it is put on.
    """

    def __init__(self, planar: PlanarPath, workpiece: Workpiece) -> None:
        self.planar = planar
        self.workpiece = workpiece
        n = max(int(np.ceil(planar.length / TABLE_STEP_M)), 8) + 1
        s_planar = np.linspace(0.0, planar.length, n)
        uv, _, _ = planar.evaluate(s_planar)
        surface = workpiece.project(uv)
        steps = np.linalg.norm(np.diff(surface.points_m, axis=0), axis=1)
        self._s_table = np.concatenate([[0.0], np.cumsum(steps)])
        self._planar_table = s_planar
        self.length = float(self._s_table[-1])
        self._spline: tuple[Any, Any] | None = None
        if isinstance(workpiece, MeshWorkpiece):
            from scipy.interpolate import CubicSpline  # 0.3 s to import: meshes only

            self._spline = (
                CubicSpline(self._s_table, surface.points_m),
                CubicSpline(self._s_table, surface.normals),
            )

    def planar_arc_length(self, s: ArrayLike) -> FloatArray:
        """Planar arc length at tip arc lengths s [m] (linear beyond the ends)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        inside = np.interp(s, self._s_table, self._planar_table)
        below, above = s < 0.0, s > self.length
        slope0 = self._planar_table[1] / self._s_table[1]
        slope1 = (self._planar_table[-1] - self._planar_table[-2]) / (
            self._s_table[-1] - self._s_table[-2]
        )
        inside[below] = s[below] * slope0
        inside[above] = self._planar_table[-1] + (s[above] - self.length) * slope1
        return inside

    def evaluate(self, s: ArrayLike) -> ToolPoses:
        """Tool poses at tip arc lengths s [m] (s may exceed [0, length] by a few mm)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self._spline is not None:
            points = self._spline[0](np.clip(s, 0.0, self.length))
            normals = self._spline[1](np.clip(s, 0.0, self.length))
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        else:
            uv = self.planar.points(self.planar_arc_length(s))
            points, normals = self.workpiece.placement.to_world(*self.workpiece.project_local(uv))
        return ToolPoses(points, -normals)

    @property
    def rest_points_m(self) -> FloatArray:
        """Tip arc lengths of the planar path's rest points [m] (empty if none)."""
        return np.interp(self.planar.rest_points, self._planar_table, self._s_table)

    def segment_joints_m(self) -> FloatArray:
        """Tip arc lengths of the joints between planar segments [m] (interior ones)."""
        return np.interp(self.planar.boundaries[1:-1], self._planar_table, self._s_table)

    def segment_labels(self, s: ArrayLike) -> list[str]:
        """The planar segment ("outer circle", "blend", ...) at each s."""
        return self.planar.segment_labels(self.planar_arc_length(s))
