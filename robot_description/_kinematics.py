"""Closed-form kinematics of the 3-UPS/UP + 2R hybrid robot, vectorised over N poses.

Notation (see `geometry.py` for the frames): a = u1, b = u2 the central U joint's angles, p its
extension, w1, w2 the wrist angles, O the U joint centre, e the wrist offset, L the tool length.

    R_leg = R_x(pi) R_x(a) R_y(b)           (U frame has z pointing down)
    columns: x = (cb, -sa sb, ca sb), y = (0, -ca, -sa), z = (sb, sa cb, -ca cb)
    wrist centre   c = O + (p + e) z
    tool axis      t = R_leg (sin w2, -sin w1 cos w2, cos w1 cos w2)
    tool tip       x_tip = c + L t
    leg i anchor   X_i = O + R_leg P_i + p z,   leg length l_i = |X_i - B_i|

The inverse is unique on the branch |a|, |b|, |w1|, |w2| < pi/2, p > 0 (the only branch the
robot can physically take), so "continuity along a path" holds by construction.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def compute_leg_frame(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Columns x, y, z (each N x 3) of R_leg for U angles a, b [rad]."""
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    zero = np.zeros_like(a)
    x = np.stack([cb, -sa * sb, ca * sb], axis=-1)
    y = np.stack([zero, -ca, -sa], axis=-1)
    z = np.stack([sb, sa * cb, -ca * cb], axis=-1)
    return x, y, z


def compute_joints_from_pose(
    origin: FloatArray,
    wrist_offset: float,
    tool_length: float,
    tip: FloatArray,
    axis: FloatArray,
) -> FloatArray:
    """Serial-equivalent joints q (N x 5) of tool poses (tip N x 3 [m], unit axis N x 3)."""
    centre = tip - tool_length * axis
    d = centre - origin
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    n = d / r[:, None]
    a = np.arctan2(n[:, 1], -n[:, 2])
    b = np.arctan2(n[:, 0], np.hypot(n[:, 1], n[:, 2]))
    x, y, z = compute_leg_frame(a, b)
    ax = np.einsum("ij,ij->i", x, axis)
    ay = np.einsum("ij,ij->i", y, axis)
    az = np.einsum("ij,ij->i", z, axis)
    w2 = np.arctan2(ax, np.hypot(ay, az))
    w1 = np.arctan2(-ay, az)
    return np.stack([a, b, r - wrist_offset, w1, w2], axis=-1)


def compute_tool_from_joints(
    origin: FloatArray, wrist_offset: float, tool_length: float, q: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tool tip (N x 3) [m], tool axis (N x 3) and tool rotation (N x 3 x 3) of joints q."""
    x, y, z = compute_leg_frame(q[:, 0], q[:, 1])
    s1, c1, s2, c2 = np.sin(q[:, 3]), np.cos(q[:, 3]), np.sin(q[:, 4]), np.cos(q[:, 4])
    r_leg = np.stack([x, y, z], axis=-1)
    # R_x(w1) R_y(w2), see the module docstring.
    r_wrist = np.empty((q.shape[0], 3, 3))
    r_wrist[:, 0] = np.stack([c2, np.zeros_like(c2), s2], axis=-1)
    r_wrist[:, 1] = np.stack([s1 * s2, c1, -s1 * c2], axis=-1)
    r_wrist[:, 2] = np.stack([-c1 * s2, s1, c1 * c2], axis=-1)
    rotation = r_leg @ r_wrist
    axis = rotation[:, :, 2]
    tip = origin + (q[:, 2:3] + wrist_offset) * z + tool_length * axis
    return tip, axis, rotation


def compute_leg_vectors(
    origin: FloatArray, base_anchors: FloatArray, platform_anchors: FloatArray, q: FloatArray
) -> FloatArray:
    """Vectors from base anchor to platform anchor, N x 3 legs x 3 [m]."""
    x, y, z = compute_leg_frame(q[:, 0], q[:, 1])
    depth = platform_anchors[None, :, 2] + q[:, 2:3]  # N x 3
    return (
        origin
        + x[:, None, :] * platform_anchors[None, :, 0:1]
        + y[:, None, :] * platform_anchors[None, :, 1:2]
        + z[:, None, :] * depth[:, :, None]
        - base_anchors[None, :, :]
    )


def compute_leg_jacobian(
    origin: FloatArray, base_anchors: FloatArray, platform_anchors: FloatArray, q: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Leg lengths (N x 3) [m] and their derivatives d l / d(a, b, p) (N x 3 x 3)."""
    a, b = q[:, 0], q[:, 1]
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    zero = np.zeros_like(a)
    dx_da = np.stack([zero, -ca * sb, -sa * sb], axis=-1)
    dx_db = np.stack([-sb, -sa * cb, ca * cb], axis=-1)
    dy_da = np.stack([zero, sa, -ca], axis=-1)
    dz_da = np.stack([zero, ca * cb, sa * cb], axis=-1)
    dz_db = np.stack([cb, -sa * sb, ca * sb], axis=-1)
    _, _, z = compute_leg_frame(a, b)
    vectors = compute_leg_vectors(origin, base_anchors, platform_anchors, q)
    lengths = np.sqrt(np.einsum("nik,nik->ni", vectors, vectors))
    px = platform_anchors[None, :, 0:1]
    py = platform_anchors[None, :, 1:2]
    depth = (platform_anchors[None, :, 2] + q[:, 2:3])[:, :, None]
    dX_da = dx_da[:, None] * px + dy_da[:, None] * py + dz_da[:, None] * depth
    dX_db = dx_db[:, None] * px + dz_db[:, None] * depth
    dX_dp = np.broadcast_to(z[:, None, :], vectors.shape)
    unit = vectors / lengths[:, :, None]
    jacobian = np.stack(
        [
            np.einsum("nik,nik->ni", unit, dX_da),
            np.einsum("nik,nik->ni", unit, dX_db),
            np.einsum("nik,nik->ni", unit, dX_dp),
        ],
        axis=-1,
    )
    return lengths, jacobian
