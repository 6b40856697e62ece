"""The force controller's sample, composed of its kernels, and the linear closed loop.

Each part has its own parameter and state vectors and its own module, so that the code a port
to the machine would run reads part by part:

    front end (here)        sensor low-pass, setpoint clip and step shaping
    law                     `_impedance_law.impedance_step` (ordinary, fixed y_d) or
                            `_adaptive_law.adaptive_step` (estimates, Eq. 25 target)
    supervisor              `_supervisor`: reference limits, then the valve bound
    inner loop              `_inner_loop`: PVA feedback on a Kalman filter of (y, y', F_p,
                            F_e), corrected with the sample's measurements, then
                            predicted with the command actually sent

`Controller` bundles the vectors as a tuple (P_front, P_impedance, P_adaptive, P_supervisor,
P_inner) and the same for the states. Everything is scalar code on float arrays: nothing is
allocated per step, and it compiles with numba.

Sensor lag: the law compares the force with the setpoint lagged as the sensor lags the force (its
low-pass and sample-and-hold as one first-order lag), and feeds the setpoint's own change
forward unlagged: a lagged measurement of a well-fed step then shows no error to correct (the
loop would otherwise push on the lag and overshoot).

Setpoint shaping: a jump of F_d (more than `P_JUMP` in one sample) is replaced by a critically
damped second-order transition of bandwidth w; between jumps the setpoint passes unchanged,
so ramps and sines are fed forward without the lag a shaping filter would add.
"""

from __future__ import annotations

import numpy as np

from force_control import _adaptive_law as ada
from force_control import _impedance_law as imp
from force_control import _inner_loop as inner
from force_control import _supervisor as sup
from force_control._jit import njit

P_DT = 0
P_ALPHA = 1  # sensor low-pass coefficient
P_F_MAX = 2  # setpoint clip [N]
P_SHAPE_W = 3  # [rad/s]; 0: no shaping
P_JUMP = 4  # a setpoint change larger than this in one sample is a step [N]
P_ADAPTIVE = 5  # 1: the adaptive law, 0: the ordinary one
P_LAG = 6  # the sensor's lag as a first-order coefficient per sample (1: none)
N_PARAMS = 7

S_F_FILT = 0
S_RESIDUAL = 1  # shaped setpoint = F_d + residual
S_D_RESIDUAL = 2
S_F_D_PREVIOUS = 3
S_F_S = 4  # the shaped setpoint of the last sample
S_F_LAGGED = 5  # that setpoint lagged as the sensor lags the force [N]
N_STATE = 6

# row layout of a simulation's output
OUT_F_TRUE, OUT_F_MEAS, OUT_Y, OUT_U, OUT_K_HAT, OUT_Y_HAT, OUT_Y_R, OUT_Y_0, OUT_F_S = range(9)
N_OUT = 9


@njit(inline=True)
def reset_front(p: np.ndarray, s: np.ndarray) -> None:
    """No filtered force yet; the first setpoint is taken as it is."""
    s[:] = 0.0
    s[S_F_D_PREVIOUS] = -1.0


@njit(inline=True)
def front_step(p: np.ndarray, s: np.ndarray, f_measured: float, f_desired: float) -> float:
    """Filter the force (kept in the state) and shape the setpoint; returns the setpoint [N]."""
    s[S_F_FILT] += p[P_ALPHA] * (f_measured - s[S_F_FILT])
    f_d = min(max(f_desired, 0.0), p[P_F_MAX])
    w = p[P_SHAPE_W]
    if w > 0.0:
        if s[S_F_D_PREVIOUS] >= 0.0 and abs(f_d - s[S_F_D_PREVIOUS]) > p[P_JUMP]:
            s[S_RESIDUAL] -= f_d - s[S_F_D_PREVIOUS]
        s[S_F_D_PREVIOUS] = f_d
        dt = p[P_DT]
        s[S_D_RESIDUAL] += dt * (-w * w * s[S_RESIDUAL] - 2.0 * w * s[S_D_RESIDUAL])
        s[S_RESIDUAL] += dt * s[S_D_RESIDUAL]
        f_d = min(max(f_d + s[S_RESIDUAL], 0.0), p[P_F_MAX])
    s[S_F_S] = f_d
    if p[P_LAG] < 1.0:
        s[S_F_LAGGED] += p[P_LAG] * (f_d - s[S_F_LAGGED])
    else:
        s[S_F_LAGGED] = f_d
    return f_d


@njit(inline=True)
def controller_step(
    params: tuple, states: tuple, f_measured: float, y: float, f_desired: float
) -> float:
    """One controller sample: measured force [N] and piston position [m] in, valve volts out."""
    pf, pi, pa, ps, pl = params
    sf, si, sa, ss, sl = states
    f_d = front_step(pf, sf, f_measured, f_desired)
    f = sf[S_F_FILT]
    first = ss[sup.S_EVER] < 0.5
    onset = sup.observe_contact(ps, ss, f, y)
    contact = ss[sup.S_CONTACT] > 0.5
    if onset and pf[P_ADAPTIVE] > 0.5 and pf[P_SHAPE_W] > 0.0:
        # A new surface is loaded from the force it is met with, while the estimator learns.
        raw = sf[S_F_D_PREVIOUS]
        sf[S_RESIDUAL] = min(f - raw, 0.0)
        sf[S_D_RESIDUAL] = 0.0
        f_d = raw + sf[S_RESIDUAL]
        sf[S_F_S] = f_d
        sf[S_F_LAGGED] = f_d
    if pf[P_ADAPTIVE] > 0.5:
        k_s = ss[sup.S_K_SECANT]
        # At the first contact the law starts from the piston, not from where the approach's
        # reference ran ahead of it (the position loop's lag 3 v / p: 45 um at 3 mm/s, 13 N on
        # 3e5 N/m); at a re-contact from the reference held during the loss.
        start = y if onset and first else ss[sup.S_Y_R]
        capped = ss[sup.S_CAPPED] > 0.5  # the last valve command was cut at the force cap
        measured = ss[sup.S_SECANT_SET] > 0.5
        k_t = ss[sup.S_T_K]  # the stiffness tracker's mean
        f_lag = sf[S_F_LAGGED]
        y_r = ada.adaptive_step(
            pa, sa, pi, si, f_d, f_lag, f, y, contact, onset, start, k_s, capped, measured, k_t
        )
        if onset:
            # Back on a surface that receded from the pad: it goes on at the rate measured.
            v_e = sup.resumed_surface_velocity(ss)
            sa[ada.S_V_S] = min(max(v_e, -pa[ada.P_V_MAX]), pa[ada.P_V_MAX])
        target = sa[ada.S_Y_I]
    else:
        y_r = imp.impedance_step(pi, si, f_d, f)
        target = pi[imp.P_Y_D]
    f_set = min(max(f_desired, 0.0), pf[P_F_MAX])
    y_safe = sup.supervise_reference(ps, ss, y_r, f, y, f_d, f_set)
    if y_safe != y_r:
        if pf[P_ADAPTIVE] > 0.5 and sa[ada.S_Y_I] > y_safe:
            sa[ada.S_Y_I] = y_safe  # the law's base does not run ahead of what was sent
            target = y_safe
        imp.hold_reference(si, y_safe, target)
    inner.track_storm(pl, sl, f - sf[S_F_LAGGED], contact)
    quiet = inner.is_quiet(pl, sl, f_set, contact, ss[sup.S_K_SECANT])
    inner.observer_correct(pl, sl, y, f, ss[sup.S_HOLDING] > 0.5, quiet)
    u = inner.inner_loop_command(pl, sl, y_safe, y)
    u_friction = inner.friction_feedforward(pl, sl, y_safe, contact)
    u = sup.supervise_valve(ps, ss, u + u_friction, f_d, sl[inner.S_X2], sl[inner.S_X3], f, y)
    sent, u = inner.valve_command(pl, sl, u, y)
    inner.observer_predict(pl, sl, u - u_friction, y, f)
    return sent


@njit(inline=True)
def record_sample(
    out: np.ndarray,
    k: int,
    states: tuple,
    f_true: float,
    f_meas: float,
    y: float,
    u: float,
) -> None:
    """Row k of a simulation's output: forces, piston, valve, estimates, reference."""
    sf, _, sa, ss, _ = states
    out[k, OUT_F_TRUE] = f_true
    out[k, OUT_F_MEAS] = f_meas
    out[k, OUT_Y] = y
    out[k, OUT_U] = u
    out[k, OUT_K_HAT] = sa[ada.S_K_HAT]
    out[k, OUT_Y_HAT] = ada.surface_estimate(sa)
    out[k, OUT_Y_R] = ss[sup.S_Y_R]
    out[k, OUT_Y_0] = sa[ada.S_Y_0]
    out[k, OUT_F_S] = sf[S_F_S]


@njit
def run_linear_loop(
    params: tuple,
    states: tuple,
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
            f_meas = f_true + noise[k, 0]
        u = controller_step(params, states, f_meas, x1 + noise[k, 1], f_d[k])
        record_sample(out, k, states, f_true, f_meas, x1, u)
        m = mode[k] if in_contact else 0
        w = (k_e[k] * y_e[k] if in_contact else 0.0) + disturbance[k]
        n1 = ad[m, 0, 0] * x1 + ad[m, 0, 1] * x2 + ad[m, 0, 2] * x3 + bd[m, 0, 0] * u
        n1 += bd[m, 0, 1] * w
        n2 = ad[m, 1, 0] * x1 + ad[m, 1, 1] * x2 + ad[m, 1, 2] * x3 + bd[m, 1, 0] * u
        n2 += bd[m, 1, 1] * w
        n3 = ad[m, 2, 0] * x1 + ad[m, 2, 1] * x2 + ad[m, 2, 2] * x3 + bd[m, 2, 0] * u
        n3 += bd[m, 2, 1] * w
        if n1 < 0.0:
            n1 = 0.0
            n2 = max(n2, 0.0)
        elif n1 > stroke:
            n1 = stroke
            n2 = min(n2, 0.0)
        x1, x2, x3 = n1, n2, n3
