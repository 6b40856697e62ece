"""Closed-form kinematics of the 3-UPS/UP + 2R hybrid robot: numba kernels over N poses.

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

Every kernel is a scalar loop over the poses compiled by numba (one pass over memory, no
N x 3 x 3 temporaries): the planner evaluates them at every servo sample of hour-long jobs.
All kernels live in this file: numba's on-disk cache only notices changes to a kernel's own
file. The per-pose helpers are inlined by numba (`inline="always"`): a call that passes arrays
costs two atomic reference counts per array, which tripled the Newton FK's time. Inputs are
C-contiguous float64 arrays (the callers in `hybrid_robot.py` make sure).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

FK_CONVERGED, FK_NOT_CONVERGED, FK_SINGULAR = 0, 1, 2
"""Status codes of `solve_from_actuators` per pose."""


@njit(cache=True, nogil=True, inline="always")
def _leg_lengths(origin, base, platform, sa, ca, sb, cb, p, out, row):
    """Leg lengths of one pose into out[row, 0:3]."""
    for k in range(3):
        px, py, depth = platform[k, 0], platform[k, 1], platform[k, 2] + p
        dx = origin[0] + cb * px + sb * depth - base[k, 0]
        dy = origin[1] - sa * sb * px - ca * py + sa * cb * depth - base[k, 1]
        dz = origin[2] + ca * sb * px - sa * py - ca * cb * depth - base[k, 2]
        out[row, k] = math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True, inline="always")
def _leg_jacobian_one(origin, base, platform, a, b, p, lengths, jac):
    """Leg lengths (3) and d l / d(a, b, p) (3 x 3) of one pose, into lengths and jac."""
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    for k in range(3):
        px, py, depth = platform[k, 0], platform[k, 1], platform[k, 2] + p
        dx = origin[0] + cb * px + sb * depth - base[k, 0]
        dy = origin[1] - sa * sb * px - ca * py + sa * cb * depth - base[k, 1]
        dz = origin[2] + ca * sb * px - sa * py - ca * cb * depth - base[k, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        lengths[k] = length
        # d X / da = dx/da px + dy/da py + dz/da depth (dx/da = (0, -ca sb, -sa sb), ...).
        da_y = -ca * sb * px + sa * py + ca * cb * depth
        da_z = -sa * sb * px - ca * py + sa * cb * depth
        db_x = -sb * px + cb * depth
        db_y = -sa * cb * px - sa * sb * depth
        db_z = ca * cb * px + ca * sb * depth
        jac[k, 0] = (dy * da_y + dz * da_z) / length
        jac[k, 1] = (dx * db_x + dy * db_y + dz * db_z) / length
        jac[k, 2] = (dx * sb + dy * sa * cb - dz * ca * cb) / length


@njit(cache=True, nogil=True)
def _solve_inverse_kinematics(origin, wrist_offset, tool_length, base, platform, tip, axis):
    """Everything of the IK but its four arctangents, whose arguments go to `angles`.

    Returns q (N x 5) with the extension filled in, actuators (N x 5) with the leg lengths
    filled in, and angles (4 x 2 x N): (y, x) of a, b, w1, w2 (numpy's vectorised arctan2
    is several times faster than a scalar one in the loop).
    """
    n = tip.shape[0]
    q = np.empty((n, 5))
    actuators = np.empty((n, 5))
    angles = np.empty((4, 2, n))
    for i in range(n):
        norm = math.sqrt(axis[i, 0] ** 2 + axis[i, 1] ** 2 + axis[i, 2] ** 2)
        tx, ty, tz = axis[i, 0] / norm, axis[i, 1] / norm, axis[i, 2] / norm
        cx = tip[i, 0] - tool_length * tx - origin[0]
        cy = tip[i, 1] - tool_length * ty - origin[1]
        cz = tip[i, 2] - tool_length * tz - origin[2]
        r = math.sqrt(cx * cx + cy * cy + cz * cz)
        # The central leg along n = c / r: a = atan2(n_y, -n_z), b = atan2(n_x, rho) with
        # rho = hypot(n_y, n_z); their sines and cosines follow without trigonometry.
        nx, ny, nz = cx / r, cy / r, cz / r
        rho = math.sqrt(ny * ny + nz * nz)
        sa, ca = (ny / rho, -nz / rho) if rho > 0.0 else (0.0, 1.0)
        sb, cb = nx, rho
        # The axis in the leg frame: w2 = atan2(ax, hypot(ay, az)), w1 = atan2(-ay, az).
        ax = cb * tx - sa * sb * ty + ca * sb * tz
        ay = -ca * ty - sa * tz
        az = sb * tx + sa * cb * ty - ca * cb * tz
        angles[0, 0, i], angles[0, 1, i] = ny, -nz
        angles[1, 0, i], angles[1, 1, i] = nx, rho
        angles[2, 0, i], angles[2, 1, i] = -ay, az
        angles[3, 0, i], angles[3, 1, i] = ax, math.sqrt(ay * ay + az * az)
        p = r - wrist_offset
        q[i, 2] = p
        _leg_lengths(origin, base, platform, sa, ca, sb, cb, p, actuators, i)
    return q, actuators, angles


def solve_inverse_kinematics(origin, wrist_offset, tool_length, base, platform, tip, axis):
    """Joints q (N x 5) and actuators (N x 5) of tool poses (tip N x 3 [m], axis N x 3).

    The axes are normalised here (the caller has checked that they are close to unit).
    """
    q, actuators, angles = _solve_inverse_kinematics(
        origin, wrist_offset, tool_length, base, platform, tip, axis
    )
    a, b, w1, w2 = np.arctan2(angles[:, 0], angles[:, 1])
    q[:, 0], q[:, 1], q[:, 3], q[:, 4] = a, b, w1, w2
    actuators[:, 3], actuators[:, 4] = w1, w2
    return q, actuators


@njit(cache=True, nogil=True)
def compute_actuators(origin, base, platform, q):
    """Actuator coordinates (N x 5: leg lengths [m], wrist angles [rad]) of joints q."""
    n = q.shape[0]
    actuators = np.empty((n, 5))
    for i in range(n):
        a, b = q[i, 0], q[i, 1]
        _leg_lengths(
            origin, base, platform, math.sin(a), math.cos(a), math.sin(b), math.cos(b),
            q[i, 2], actuators, i,
        )  # fmt: skip
        actuators[i, 3], actuators[i, 4] = q[i, 3], q[i, 4]
    return actuators


@njit(cache=True, nogil=True)
def compute_tool_from_joints(origin, wrist_offset, tool_length, q):
    """Tool tip (N x 3) [m], tool axis (N x 3) and tool rotation (N x 3 x 3) of joints q."""
    n = q.shape[0]
    tip = np.empty((n, 3))
    axis = np.empty((n, 3))
    rotation = np.empty((n, 3, 3))
    leg = np.empty((3, 3))
    wrist = np.empty((3, 3))
    for i in range(n):
        sa, ca, sb, cb = math.sin(q[i, 0]), math.cos(q[i, 0]), math.sin(q[i, 1]), math.cos(q[i, 1])
        s1, c1, s2, c2 = math.sin(q[i, 3]), math.cos(q[i, 3]), math.sin(q[i, 4]), math.cos(q[i, 4])
        # R_leg: columns x, y, z; R_wrist = R_x(w1) R_y(w2).
        leg[0, 0], leg[0, 1], leg[0, 2] = cb, 0.0, sb
        leg[1, 0], leg[1, 1], leg[1, 2] = -sa * sb, -ca, sa * cb
        leg[2, 0], leg[2, 1], leg[2, 2] = ca * sb, -sa, -ca * cb
        wrist[0, 0], wrist[0, 1], wrist[0, 2] = c2, 0.0, s2
        wrist[1, 0], wrist[1, 1], wrist[1, 2] = s1 * s2, c1, -s1 * c2
        wrist[2, 0], wrist[2, 1], wrist[2, 2] = -c1 * s2, s1, c1 * c2
        for r in range(3):
            for c in range(3):
                rotation[i, r, c] = (
                    leg[r, 0] * wrist[0, c] + leg[r, 1] * wrist[1, c] + leg[r, 2] * wrist[2, c]
                )
        reach = q[i, 2] + wrist_offset
        for r in range(3):
            axis[i, r] = rotation[i, r, 2]
            tip[i, r] = origin[r] + reach * leg[r, 2] + tool_length * rotation[i, r, 2]
    return tip, axis, rotation


@njit(cache=True, nogil=True)
def compute_leg_jacobian(origin, base, platform, q):
    """Leg lengths (N x 3) [m] and their derivatives d l / d(a, b, p) (N x 3 x 3)."""
    n = q.shape[0]
    lengths = np.empty((n, 3))
    jac = np.empty((n, 3, 3))
    for i in range(n):
        _leg_jacobian_one(origin, base, platform, q[i, 0], q[i, 1], q[i, 2], lengths[i], jac[i])
    return lengths, jac


@njit(cache=True, nogil=True, inline="always")
def _tip_and_axis_one(origin, wrist_offset, tool_length, a, b, p, w1, w2, tip, axis, row):
    """Tool tip and axis of one pose into tip[row], axis[row]."""
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    s1, c1, s2, c2 = math.sin(w1), math.cos(w1), math.sin(w2), math.cos(w2)
    # t = R_leg (sin w2, -sin w1 cos w2, cos w1 cos w2), columns x, y, z of R_leg.
    u, v, w = s2, -s1 * c2, c1 * c2
    axis[row, 0] = cb * u + sb * w
    axis[row, 1] = -sa * sb * u - ca * v + sa * cb * w
    axis[row, 2] = ca * sb * u - sa * v - ca * cb * w
    reach = p + wrist_offset
    tip[row, 0] = origin[0] + reach * sb + tool_length * axis[row, 0]
    tip[row, 1] = origin[1] + reach * sa * cb + tool_length * axis[row, 1]
    tip[row, 2] = origin[2] - reach * ca * cb + tool_length * axis[row, 2]


@njit(cache=True, nogil=True)
def solve_from_actuators(
    origin, wrist_offset, tool_length, base, platform, actuators, guess, tolerance, iterations
):
    """Newton on the leg equations, then the tool pose: q, tip, axis, residual, status.

    actuators: N x 5 (legs [m], wrist [rad]); guess: (a, b, p) to start from in its first
    three columns, N rows or one row for all. Returns joints q (N x 5), tool tip (N x 3) [m]
    and axis (N x 3), the final residual (N) [m] and the status per pose: FK_CONVERGED,
    FK_NOT_CONVERGED (residual above tolerance after `iterations` steps) or FK_SINGULAR (a leg
    Jacobian with zero determinant). The residual is checked before the Jacobian is formed: a
    guess that already fits (the verification's case) costs one evaluation of the legs. (The
    iteration is written out here, not in a helper: numba compiled it three times slower.)
    """
    n = actuators.shape[0]
    q = np.empty((n, 5))
    tip = np.empty((n, 3))
    axis = np.empty((n, 3))
    residual = np.empty(n)
    status = np.empty(n, dtype=np.int8)
    out = np.empty((1, 3))
    spare = np.empty(3)
    jac = np.empty((3, 3))
    for i in range(n):
        g = i if guess.shape[0] == n else 0
        x0, x1, x2 = guess[g, 0], guess[g, 1], guess[g, 2]
        state = FK_NOT_CONVERGED
        worst = np.inf
        for step in range(iterations + 1):
            sa, ca, sb, cb = math.sin(x0), math.cos(x0), math.sin(x1), math.cos(x1)
            _leg_lengths(origin, base, platform, sa, ca, sb, cb, x2, out, 0)
            r0 = out[0, 0] - actuators[i, 0]
            r1 = out[0, 1] - actuators[i, 1]
            r2 = out[0, 2] - actuators[i, 2]
            worst = max(abs(r0), abs(r1), abs(r2))
            if worst <= tolerance:
                state = FK_CONVERGED
                break
            if step == iterations:
                break
            _leg_jacobian_one(origin, base, platform, x0, x1, x2, spare, jac)
            # Cramer's rule on the 3 x 3 system jac dx = r.
            c00 = jac[1, 1] * jac[2, 2] - jac[1, 2] * jac[2, 1]
            c01 = jac[1, 2] * jac[2, 0] - jac[1, 0] * jac[2, 2]
            c02 = jac[1, 0] * jac[2, 1] - jac[1, 1] * jac[2, 0]
            det = jac[0, 0] * c00 + jac[0, 1] * c01 + jac[0, 2] * c02
            if det == 0.0 or not math.isfinite(det):
                state = FK_SINGULAR
                break
            c10 = jac[0, 2] * jac[2, 1] - jac[0, 1] * jac[2, 2]
            c11 = jac[0, 0] * jac[2, 2] - jac[0, 2] * jac[2, 0]
            c12 = jac[0, 1] * jac[2, 0] - jac[0, 0] * jac[2, 1]
            c20 = jac[0, 1] * jac[1, 2] - jac[0, 2] * jac[1, 1]
            c21 = jac[0, 2] * jac[1, 0] - jac[0, 0] * jac[1, 2]
            c22 = jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]
            x0 -= (c00 * r0 + c10 * r1 + c20 * r2) / det
            x1 -= (c01 * r0 + c11 * r1 + c21 * r2) / det
            x2 -= (c02 * r0 + c12 * r1 + c22 * r2) / det
        residual[i] = worst
        status[i] = state
        q[i, 0], q[i, 1], q[i, 2] = x0, x1, x2
        q[i, 3], q[i, 4] = actuators[i, 3], actuators[i, 4]
        _tip_and_axis_one(
            origin, wrist_offset, tool_length, x0, x1, x2, actuators[i, 3], actuators[i, 4],
            tip, axis, i,
        )  # fmt: skip
    return q, tip, axis, residual, status


@njit(cache=True, nogil=True, inline="always")
def _symmetric_eigenvalue_extremes(g):
    """Smallest and largest eigenvalue of a symmetric 3 x 3 matrix (Smith's closed form)."""
    off = g[0, 1] ** 2 + g[0, 2] ** 2 + g[1, 2] ** 2
    mean = (g[0, 0] + g[1, 1] + g[2, 2]) / 3.0
    spread = (g[0, 0] - mean) ** 2 + (g[1, 1] - mean) ** 2 + (g[2, 2] - mean) ** 2 + 2.0 * off
    scale = math.sqrt(spread / 6.0)
    if scale == 0.0:
        return mean, mean
    b00, b11, b22 = (g[0, 0] - mean) / scale, (g[1, 1] - mean) / scale, (g[2, 2] - mean) / scale
    b01, b02, b12 = g[0, 1] / scale, g[0, 2] / scale, g[1, 2] / scale
    det = (
        b00 * (b11 * b22 - b12 * b12)
        - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02)
    )
    phi = math.acos(min(max(0.5 * det, -1.0), 1.0)) / 3.0
    largest = mean + 2.0 * scale * math.cos(phi)
    smallest = mean + 2.0 * scale * math.cos(phi + 2.0 * math.pi / 3.0)
    return smallest, largest


@njit(cache=True, nogil=True)
def compute_singularity_measure(origin, base, platform, wrist_offset, q):
    """min(inverse condition of d l / d(wrist centre), |cos w2|) per pose (N)."""
    n = q.shape[0]
    measure = np.empty(n)
    lengths = np.empty(3)
    dl_dq = np.empty((3, 3))
    dc_dq = np.empty((3, 3))
    inverse = np.empty((3, 3))
    m = np.empty((3, 3))
    gram = np.empty((3, 3))
    for i in range(n):
        a, b, p = q[i, 0], q[i, 1], q[i, 2]
        _leg_jacobian_one(origin, base, platform, a, b, p, lengths, dl_dq)
        sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
        reach = p + wrist_offset
        # Columns: d c / da = reach dz/da, d c / db = reach dz/db, d c / dp = z.
        dc_dq[0, 0], dc_dq[1, 0], dc_dq[2, 0] = 0.0, reach * ca * cb, reach * sa * cb
        dc_dq[0, 1], dc_dq[1, 1], dc_dq[2, 1] = reach * cb, -reach * sa * sb, reach * ca * sb
        dc_dq[0, 2], dc_dq[1, 2], dc_dq[2, 2] = sb, sa * cb, -ca * cb
        det = (
            dc_dq[0, 0] * (dc_dq[1, 1] * dc_dq[2, 2] - dc_dq[1, 2] * dc_dq[2, 1])
            - dc_dq[0, 1] * (dc_dq[1, 0] * dc_dq[2, 2] - dc_dq[1, 2] * dc_dq[2, 0])
            + dc_dq[0, 2] * (dc_dq[1, 0] * dc_dq[2, 1] - dc_dq[1, 1] * dc_dq[2, 0])
        )
        for r in range(3):
            for c in range(3):
                r1, r2 = (c + 1) % 3, (c + 2) % 3
                c1, c2 = (r + 1) % 3, (r + 2) % 3
                inverse[r, c] = (
                    dc_dq[r1, c1] * dc_dq[r2, c2] - dc_dq[r1, c2] * dc_dq[r2, c1]
                ) / det
        for r in range(3):
            for c in range(3):
                m[r, c] = (
                    dl_dq[r, 0] * inverse[0, c]
                    + dl_dq[r, 1] * inverse[1, c]
                    + (dl_dq[r, 2] * inverse[2, c])
                )
        for r in range(3):
            for c in range(3):
                gram[r, c] = m[0, r] * m[0, c] + m[1, r] * m[1, c] + m[2, r] * m[2, c]
        smallest, largest = _symmetric_eigenvalue_extremes(gram)
        parallel = math.sqrt(max(smallest, 0.0) / largest)
        measure[i] = min(parallel, abs(math.cos(q[i, 4])))
    return measure


@njit(cache=True, nogil=True)
def compute_limit_extremes(q, actuators):
    """Smallest and largest value (7 each) of every position-type limit over the poses.

    The tilt is acos(cos a cos b): its extremes come from those of the cosine product (one
    arccosine each, not one per pose). A NaN makes its limit's extremes -inf and inf.
    """
    low = np.full(7, np.inf)
    high = np.full(7, -np.inf)
    cos_low, cos_high = np.inf, -np.inf
    for i in range(q.shape[0]):
        c = math.cos(q[i, 0]) * math.cos(q[i, 1])
        if not (c >= cos_low):
            cos_low = c if c == c else -np.inf
        if not (c <= cos_high):
            cos_high = c if c == c else np.inf
        for k in range(6):
            value = q[i, 2] if k == 0 else actuators[i, k - 1]
            if not (value >= low[k + 1]):
                low[k + 1] = value if value == value else -np.inf
            if not (value <= high[k + 1]):
                high[k + 1] = value if value == value else np.inf
    if q.shape[0] > 0:
        nan = not (math.isfinite(cos_low) and math.isfinite(cos_high))
        low[0] = -np.inf if nan else math.acos(min(max(cos_high, -1.0), 1.0))
        high[0] = np.inf if nan else math.acos(min(max(cos_low, -1.0), 1.0))
    return low, high


@njit(cache=True, nogil=True)
def compute_limit_values(q, actuators):
    """Position-type limit values (N x 7): tilt [rad], extension [m], legs [m], wrist [rad]."""
    n = q.shape[0]
    values = np.empty((n, 7))
    for i in range(n):
        values[i, 0] = math.acos(min(max(math.cos(q[i, 0]) * math.cos(q[i, 1]), -1.0), 1.0))
        values[i, 1] = q[i, 2]
        for k in range(5):
            values[i, 2 + k] = actuators[i, k]
    return values
