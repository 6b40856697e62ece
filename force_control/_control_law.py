"""The force controller's step, shared by the controller objects and the simulation kernel.

Everything here is scalar code on two float arrays, `p` (parameters, read only) and `s`
(state, updated in place), so that it allocates nothing per step and compiles with numba.
The index constants name the slots; `ControllerConfig.build_parameter_vector` fills `p`.

One step, at the controller rate (paper Fig. 10):
1. force sensor low-pass, contact detection;
2. adaptive estimate of k_e and y_e (exact rank-one update of Eq. 26–28 with the regressor's
   origin where contact began, see `adaptive_impedance.py`), projected onto [k_min, k_max];
   at contact onset y_e_hat is re-anchored at the contact and the shaped setpoint restarts
   from the measured force;
3. target position y_d = y_e_hat + F_d / k_e_hat (Eq. 25), or the fixed y_d of an ordinary
   impedance controller;
4. impedance filter m_d y_f'' + b_d y_f' + k_d y_f = e (Eq. 16), exact zero-order hold, driven
   by e = F_d - F (force-error law) or e = -F (Eq. 15–16 law), optionally scaled by
   k_ref / k_e_hat so that the force loop's dynamics do not depend on the stiffness;
5. y_r = y_d + y_f, limited to the cylinder's stroke and to the position where the estimated
   force reaches the safety limit (back-calculation anti-windup);
6. inner position loop: position-velocity-acceleration feedback on a Luenberger observer of the
   cylinder (y, y', F_p), poles placed at -p (triple), scheduled by the contact stiffness.
"""

from __future__ import annotations

import math

import numpy as np

from force_control._jit import njit

# ---- parameter slots --------------------------------------------------------------------
P_DT = 0
P_LAW = 1  # 0: e = F_d - F (force-error law), 1: e = -F (Eq. 15-16)
P_NORMALISE = 2  # 1: scale e by k_ref / k_e_hat
P_K_REF = 3
P_ADAPTIVE = 4
P_ETA1 = 5
P_ETA2 = 6
P_K_MIN = 7
P_K_MAX = 8
P_CONTACT_N = 9
P_Y_D_FIXED = 10
P_F_MAX = 11
P_Y_MIN = 12
P_Y_MAX = 13
P_MASS = 14
P_DAMPING = 15
P_STIFFNESS = 16
P_GAIN = 17
P_POLE = 18
P_U_LIMIT = 19
P_ALPHA = 20
P_APPROACH_SPEED = 21
P_K_NOMINAL = 22
P_F11 = 23  # impedance filter ZOH: [y_f, v_f]+ = F [y_f, v_f] + G e
P_F12 = 24
P_F21 = 25
P_F22 = 26
P_G1 = 27
P_G2 = 28
P_AO = 29  # observer A (3x3, row-major), then B (3x2), then L (3)
P_BO = 38
P_LO = 44
P_SHAPE_W = 47  # setpoint shaping: critically damped 2nd order at this bandwidth (0: off)
P_SEARCH_DELAY = 48  # after a loss of contact, hold this long before searching [s]
P_ANCHOR = 49  # 1: re-anchor the estimator where contact begins (0: the paper's fixed origin)
N_PARAMS = 50

# ---- state slots ------------------------------------------------------------------------
S_K_HAT = 0
S_KY_HAT = 1  # k_e_hat (y_e_hat - y_0), the estimator's second coordinate
S_Y_F = 2
S_V_F = 3
S_F_FILT = 4
S_Y_R = 5
S_CONTACT = 6
S_Y_D = 7
S_U = 8
S_X1 = 9  # observer: piston position, velocity, pressure force
S_X2 = 10
S_X3 = 11
S_E_HAT = 12  # last estimator residual F_hat - F [N]
S_F_S = 13  # shaped setpoint and its rate
S_DF_S = 14
S_T_LOST = 15  # time since contact was lost [s]; < 0 before the first contact
S_CONTACT_PREV = 16
S_Y_0 = 17  # origin of the estimator's regressor (where contact began) [m]
N_STATE = 18


@njit
def reset_state(p: np.ndarray, s: np.ndarray, k_hat0: float, y_hat0: float, y0: float) -> None:
    """Initial state: estimates k_hat0 [N/m], y_hat0 [m], piston at rest at y0 [m]."""
    for i in range(N_STATE):
        s[i] = 0.0
    s[S_K_HAT] = k_hat0
    s[S_KY_HAT] = k_hat0 * y_hat0  # with y_0 = 0 until the first contact
    s[S_X1] = y0
    s[S_Y_R] = y0
    s[S_Y_D] = y0
    s[S_F_S] = -1.0  # not started: the first setpoint is taken as it is
    s[S_T_LOST] = -1.0


@njit
def controller_step(
    p: np.ndarray, s: np.ndarray, f_measured: float, y_measured: float, f_desired: float
) -> float:
    """One controller sample: measured force [N] and piston position [m] in, valve volts out."""
    dt = p[P_DT]
    # 1. sensor filter and contact
    s[S_F_FILT] += p[P_ALPHA] * (f_measured - s[S_F_FILT])
    f = s[S_F_FILT]
    contact = f > p[P_CONTACT_N]
    s[S_CONTACT] = 1.0 if contact else 0.0
    f_d = min(max(f_desired, 0.0), p[P_F_MAX])
    w = p[P_SHAPE_W]
    if w > 0.0:
        # Setpoint shaping: F_s'' = w^2 (F_d - F_s) - 2 w F_s' (semi-implicit Euler, w dt << 1).
        # It starts from the measured force when contact begins, so that a new surface is
        # loaded gradually while the estimator learns its stiffness.
        if s[S_F_S] < 0.0:
            s[S_F_S] = f_d
        if p[P_ADAPTIVE] > 0.5 and p[P_ANCHOR] > 0.5 and contact and s[S_CONTACT_PREV] < 0.5:
            s[S_F_S] = min(f, f_d)
            s[S_DF_S] = 0.0
        s[S_DF_S] += dt * (w * w * (f_d - s[S_F_S]) - 2.0 * w * s[S_DF_S])
        s[S_F_S] += dt * s[S_DF_S]
        f_d = s[S_F_S]
    # 2. estimator (frozen out of contact, where F = k_e (y - y_e) does not hold)
    y = y_measured
    onset = p[P_ADAPTIVE] > 0.5 and p[P_ANCHOR] > 0.5 and contact and s[S_CONTACT_PREV] < 0.5
    if onset:
        # Contact begins: the surface is here, whatever the estimate said before a lift-off.
        # The regressor's origin moves here too (F = k_e (y - y_0) - k_e (y_e - y_0)), so
        # that it varies as much as the data do and k_e is as observable as they allow.
        s[S_Y_0] = y
        s[S_KY_HAT] = -f
    s[S_CONTACT_PREV] = 1.0 if contact else 0.0
    if p[P_ADAPTIVE] > 0.5 and contact:
        k_hat = s[S_K_HAT]
        dy = y - s[S_Y_0]
        e = k_hat * dy - s[S_KY_HAT] - f  # F_hat - F, Eq. 26
        c = p[P_ETA1] * dy * dy + p[P_ETA2]
        gain = -math.expm1(-c * dt) / c  # exact flow of phi' = -Pi^-1 h h^T phi over dt
        k_hat -= p[P_ETA1] * dy * e * gain
        s[S_KY_HAT] += p[P_ETA2] * e * gain
        k_clamped = min(max(k_hat, p[P_K_MIN]), p[P_K_MAX])
        s[S_K_HAT] = k_clamped
        s[S_E_HAT] = e
    k_hat = s[S_K_HAT]
    y_hat = s[S_Y_0] + s[S_KY_HAT] / k_hat
    # 3. target position
    y_d = y_hat + f_d / k_hat if p[P_ADAPTIVE] > 0.5 else p[P_Y_D_FIXED]  # Eq. 25
    s[S_Y_D] = y_d
    if onset:
        # Keep the reference continuous across the target's jump at the new anchor.
        s[S_Y_F] = s[S_Y_R] - y_d
        s[S_V_F] = 0.0
    # 4. impedance filter
    e_imp = (f_d - f) if p[P_LAW] < 0.5 else -f
    if p[P_NORMALISE] > 0.5:
        e_imp *= p[P_K_REF] / k_hat
    y_f, v_f = s[S_Y_F], s[S_V_F]
    y_f_new = p[P_F11] * y_f + p[P_F12] * v_f + p[P_G1] * e_imp
    v_f_new = p[P_F21] * y_f + p[P_F22] * v_f + p[P_G2] * e_imp
    # 5. reference position, limited; back-calculate the filter so it does not wind up
    y_r = y_d + y_f_new
    if contact:
        s[S_T_LOST] = 0.0
    elif s[S_T_LOST] >= 0.0:
        s[S_T_LOST] += dt
    if not contact and p[P_APPROACH_SPEED] > 0.0 and f_d > p[P_CONTACT_N]:
        if 0.0 <= s[S_T_LOST] < p[P_SEARCH_DELAY] and p[P_ADAPTIVE] > 0.5:
            # A short lift-off (a gap, an edge, a bounce): the surface is most likely where it
            # was, so wait at the target the estimates give.
            y_r = y_d
        else:
            # Never touched, or gone for long: search at the approach speed rather than
            # charge at the surface (or stop short of it on a stale estimate).
            y_r = s[S_Y_R] + p[P_APPROACH_SPEED] * dt
    y_top = p[P_Y_MAX]
    if p[P_ADAPTIVE] > 0.5 or contact:
        k_lim = k_hat if p[P_ADAPTIVE] > 0.5 else p[P_K_NOMINAL]
        y_e_lim = y_hat if p[P_ADAPTIVE] > 0.5 else y - f / k_lim
        y_top = min(y_top, y_e_lim + p[P_F_MAX] / k_lim)
        if f > p[P_F_MAX]:
            # Reflex: above the safety limit, pull back by the measured excess.
            y_top = min(y_top, y - (f - p[P_F_MAX]) / k_lim)
    if y_r > y_top:
        y_r = y_top
    elif y_r < p[P_Y_MIN]:
        y_r = p[P_Y_MIN]
    if y_r != y_d + y_f_new:
        y_f_new = y_r - y_d
        v_f_new = 0.0
    s[S_Y_F] = y_f_new
    s[S_V_F] = v_f_new
    s[S_Y_R] = y_r
    # 6. inner loop: PVA feedback on the observer, poles at -p (triple)
    m, damping, g, pole = p[P_MASS], p[P_DAMPING], p[P_GAIN], p[P_POLE]
    k_env = 0.0
    if contact:
        k_env = k_hat if p[P_ADAPTIVE] > 0.5 else p[P_K_NOMINAL]
    x1, x2, x3 = s[S_X1], s[S_X2], s[S_X3]
    acceleration = (x3 - damping * x2 - f) / m
    k_a = (3.0 * pole * m - damping) / g
    k_v = (3.0 * pole * pole * m - p[P_STIFFNESS] - k_env) / g
    k_p = pole * pole * pole * m / g
    u = k_p * (y_r - y) - k_v * x2 - k_a * acceleration
    u = min(max(u, -p[P_U_LIMIT]), p[P_U_LIMIT])
    s[S_U] = u
    # observer prediction for the next sample (inputs: u and the measured force)
    r = y - x1
    a, b, lo = P_AO, P_BO, P_LO
    n1 = p[a] * x1 + p[a + 1] * x2 + p[a + 2] * x3 + p[b] * u + p[b + 1] * f + p[lo] * r
    n2 = p[a + 3] * x1 + p[a + 4] * x2 + p[a + 5] * x3 + p[b + 2] * u + p[b + 3] * f
    n2 += p[lo + 1] * r
    n3 = p[a + 6] * x1 + p[a + 7] * x2 + p[a + 8] * x3 + p[b + 4] * u + p[b + 5] * f
    n3 += p[lo + 2] * r
    s[S_X1], s[S_X2], s[S_X3] = n1, n2, n3
    return u


@njit
def record_sample(
    out: np.ndarray, k: int, s: np.ndarray, f_true: float, f_meas: float, y: float, u: float
) -> None:
    """Row k of a simulation's output: forces, piston, valve, estimates, reference, origin."""
    out[k, 0] = f_true
    out[k, 1] = f_meas
    out[k, 2] = y
    out[k, 3] = u
    out[k, 4] = s[S_K_HAT]
    out[k, 5] = s[S_Y_0] + s[S_KY_HAT] / s[S_K_HAT]
    out[k, 6] = s[S_Y_R]
    out[k, 7] = s[S_Y_0]


@njit
def run_linear_loop(
    p: np.ndarray,
    s: np.ndarray,
    ad: np.ndarray,
    bd: np.ndarray,
    mode: np.ndarray,
    k_e: np.ndarray,
    y_e: np.ndarray,
    f_d: np.ndarray,
    noise: np.ndarray,
    hold: int,
    disturbance: np.ndarray,
    x0: np.ndarray,
    stroke: float,
    out: np.ndarray,
) -> None:
    """The closed loop with the linear plant, exact ZOH matrices per contact mode (0: free).

    `disturbance` is a force on the piston along the tool axis [N] (the head's weight beyond
    what chamber b balances), held over each sample like k_e y_e.
    """
    x1, x2, x3 = x0[0], x0[1], x0[2]
    f_meas = 0.0
    for k in range(f_d.shape[0]):
        gap = x1 - y_e[k]
        in_contact = gap > 0.0
        f_true = k_e[k] * gap if in_contact else 0.0
        if k % hold == 0:  # a new sensor reading; held until the next
            f_meas = f_true + noise[k]
        u = controller_step(p, s, f_meas, x1, f_d[k])
        record_sample(out, k, s, f_true, f_meas, x1, u)
        m = mode[k] if in_contact else 0
        w = (k_e[k] * y_e[k] if in_contact else 0.0) + disturbance[k]
        n1 = (
            ad[m, 0, 0] * x1
            + ad[m, 0, 1] * x2
            + ad[m, 0, 2] * x3
            + bd[m, 0, 0] * u
            + bd[m, 0, 1] * w
        )
        n2 = (
            ad[m, 1, 0] * x1
            + ad[m, 1, 1] * x2
            + ad[m, 1, 2] * x3
            + bd[m, 1, 0] * u
            + bd[m, 1, 1] * w
        )
        n3 = (
            ad[m, 2, 0] * x1
            + ad[m, 2, 1] * x2
            + ad[m, 2, 2] * x3
            + bd[m, 2, 0] * u
            + bd[m, 2, 1] * w
        )
        if n1 < 0.0:
            n1 = 0.0
            n2 = max(n2, 0.0)
        elif n1 > stroke:
            n1 = stroke
            n2 = min(n2, 0.0)
        x1, x2, x3 = n1, n2, n3
