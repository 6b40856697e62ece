"""The preview's figuring layers: the workpiece coloured by the initial error or the residual.

Each map is a mesh over the clear aperture, 0.2 mm above the nominal surface, with vertex
colours on one diverging scale (blue low, white zero, red high; the initial error's largest
deviation from its mean saturates both). Both are in the scene under `figuring/`; the job's
`[figuring] preview_colouring` one is shown, the other hidden: the toggle is the viewer's
scene tree (open "Controls", then meshcat / figuring, and tick either).
"""

from __future__ import annotations

import math

import meshcat.geometry as mg
import numpy as np
from numpy.typing import NDArray

from planner import Workpiece
from process.visualization import PreviewScene

__all__ = ["MAP_NAMES", "add_figuring_maps", "compute_map_colours"]

FloatArray = NDArray[np.float64]
MAP_NAMES = {"initial_error": "figuring/initial_error", "residual": "figuring/residual"}
"""Scene names of the two layers, by `preview_colouring` value."""
MAX_NODES_PER_SIDE = 181
"""The layers are drawn on at most this many nodes across (decimated from the grid)."""
LIFT_M = 2e-4


def compute_map_colours(values_m: FloatArray, span_m: float) -> FloatArray:
    """RGB in [0, 1]: blue at -span, white at 0, red at +span (saturating)."""
    x = np.clip(np.asarray(values_m) / max(span_m, 1e-30), -1.0, 1.0)
    red = np.where(x < 0, 1.0 + x, 1.0)
    blue = np.where(x > 0, 1.0 - x, 1.0)
    green = 1.0 - np.abs(x)
    return np.column_stack([red, green, blue])


def _mesh(
    workpiece: Workpiece, u: FloatArray, v: FloatArray, values: FloatArray, span: float
) -> mg.TriangularMeshGeometry:
    """Triangles over the grid cells whose four nodes are inside the map (not NaN)."""
    uu, vv = np.meshgrid(u, v, indexing="ij")
    inside = np.isfinite(values)
    index = np.full(values.shape, -1)
    index[inside] = np.arange(int(inside.sum()))
    uv = np.stack([uu[inside], vv[inside]], axis=1)
    points, normals = workpiece.project(uv)
    vertices = (points + LIFT_M * normals).astype(np.float32)
    a, b = index[:-1, :-1], index[1:, :-1]
    c, d = index[1:, 1:], index[:-1, 1:]
    cells = (a >= 0) & (b >= 0) & (c >= 0) & (d >= 0)
    faces = np.concatenate(
        [np.stack([a[cells], b[cells], c[cells]], 1), np.stack([a[cells], c[cells], d[cells]], 1)]
    )
    colours = compute_map_colours(values[inside], span).astype(np.float32)
    return mg.TriangularMeshGeometry(vertices, faces.astype(np.uint32), color=colours)


def add_figuring_maps(
    scene: PreviewScene,
    workpiece: Workpiece,
    u_m: FloatArray,
    v_m: FloatArray,
    initial_m: FloatArray,
    residual_m: FloatArray,
    shown: str,
) -> None:
    """Add the initial-error and residual layers (NaN outside the aperture) to `scene`."""
    step = max(1, math.ceil(u_m.size / MAX_NODES_PER_SIDE))
    u, v = u_m[::step], v_m[::step]
    initial = initial_m[::step, ::step]
    finite = initial[np.isfinite(initial)]
    mean = float(finite.mean())
    span = float(np.max(np.abs(finite - mean)))
    # The aperture's edge on the workpiece's usable surface (the grid may reach past it).
    radius = workpiece.aperture_radius_m
    uu, vv = np.meshgrid(u, v, indexing="ij")
    off = np.hypot(uu, vv) > radius
    layers = (("initial_error", initial - mean), ("residual", residual_m[::step, ::step]))
    for key, values in layers:
        values = np.where(off, np.nan, values)
        name = MAP_NAMES[key]
        scene.objects[name] = (
            _mesh(workpiece, u, v, values, span),
            mg.MeshBasicMaterial(vertexColors=True, side=2),
        )
        scene.properties.append((name, "visible", key == shown))
