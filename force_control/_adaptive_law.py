"""Indirect adaptive impedance control (paper §3.4, Eq. 25–29): its step kernel.

Parameter layout `P_*` (`build_adaptive_parameters`), state layout `S_*`; the impedance
filter's own layout is `_impedance_law`'s. One step:
1. the estimate of (k_e, k_e (y_e - y_0)) takes the exact rank-one flow of Eq. 26–28 over the
   sample (see `adaptive_impedance.py`), k_e_hat projected onto [k_min, k_max]; frozen out of
   contact; at contact onset the regressor's origin y_0 and y_e_hat move to the contact;
2. target y_d = y_e_hat + F_d / k_e_hat (Eq. 25), i.e. y + (F_d - F_hat(y)) / k_e_hat; with
   k_e_hat softer than k_s / TARGET_STIFFNESS_RATIO the same error over that stiffness;
3. the reference y_r = base + y_f: the base is a type-2 loop on the force error scaled by the
   secant stiffness k_s the supervisor measures (F and y only, never k_e_hat),
       base' = v_s + (w_i (F_d - F) + F_d') / k_s,   v_s' = w_v w_i (F_d - F) / k_s,
   pulled towards Eq. 25's target at rate w_t by at most trust / k_s; y_f is the force-error
   impedance filter (Eq. 16) on (F_d - F) k_ref / k_s. Anti-windup: more than WINDUP_N above
   the setpoint, a base deeper than the piston is put back to it and v_s holds (takes the
   retreating piston's velocity, if under CARRIED_MAX_M_S, while the supervisor caps the valve:
   the surface carries the piston); v_s integrates only errors within VELOCITY_BAND_N, only
   once the secant is measured in the present contact and, while the setpoint moves faster
   than SETPOINT_STILL_N_PER_S, only errors against its motion (its change is fed forward; an
   error behind a moving setpoint is the loop's lag, not a moving surface), that brake at most
   BRAKE_N_PER_S / k_s; an error's part beyond VELOCITY_QUIET_N (the noise) counts
   1 + VELOCITY_EXCESS_GAIN times; and, while the setpoint stands and the error is within
   PULL_BAND_N, v_s is pulled at SURFACE_PULL_RAD_S towards the surface's measured velocity
   y' - F' / k (filtered at MEASURED_VELOCITY_RAD_S; k the stiffer of k_s and the
   supervisor's tracked stiffness). Out of contact the law asks to go on (the supervisor
   sets how fast and how far).
Nothing downstream (inner loop, supervisor) reads k_e_hat: a wrong estimate moves the
reference by at most trust / k_s; it cannot change a gain or a safety bound.
"""

from __future__ import annotations

import math

import numpy as np

from force_control import _impedance_law as imp
from force_control._jit import njit
from force_control.adaptive_impedance import AdaptiveParams
from force_control.impedance import ImpedanceParams

P_DT = 0
P_ETA1 = 1
P_ETA2 = 2
P_K_MIN = 3
P_K_MAX = 4
P_ANCHOR = 5  # 1: re-anchor the estimator where contact begins (0: the paper's fixed origin)
P_NORMALISE = 6  # 1: scale the filter's input by k_ref / k_e_hat
P_K_REF = 7
P_TRUST_N = 8  # the target stays within this force of the measured one [N]
P_INTEGRAL_W = 9  # bandwidth of the force-error integral [rad/s]
P_TRUST_W = 10  # rate of that pull [rad/s]
P_VELOCITY_W = 11  # the surface-velocity state's bandwidth [rad/s]
P_V_MAX = 12  # |v_s| bound [m/s]
P_LOOP_NUM = 13  # the inner loop's slow pole in contact: p^3 M / (3 p^2 M - k_0 + k) [rad/s]
P_LOOP_DEN = 14  # ... its numerator p^3 M [N/(m s)] and 3 p^2 M - k_0 [N/m]
P_LOOP_SHARE = 15  # w_i is at most this share of that pole
N_PARAMS = 16

S_K_HAT = 0
S_KY_HAT = 1  # k_e_hat (y_e_hat - y_0)
S_Y_0 = 2  # origin of the regressor [m]
S_E_HAT = 3  # last residual F_hat - F [N]
S_Y_D = 4  # last target [m]
S_Y_I = 5  # the reference's base: the integral of the force error [m]
S_F_PREVIOUS = 6  # setpoint of the last sample [N]
S_V_S = 7  # the surface's velocity along the axis, as the loop sees it [m/s]
S_Y_PREVIOUS = 8  # the piston's position at the last sample [m]
S_F_MEASURED_PREVIOUS = 9  # the (filtered) force of the last sample [N]
S_V_MEASURED = 10  # the surface's velocity measured from y and F, filtered [m/s]
N_STATE = 11

WINDUP_N = 3.0
"""Above the setpoint by more than this [N] (30 times the noise's rms), a base deeper than the
piston is wound up: it is put back to the piston and v_s holds, or takes the piston's velocity
while the supervisor caps the valve and the piston retreats (see `adaptive_step`). 2 N cost a
nonlinear F_d = 2 N hold at 3e5 N/m its steady state (the impact is 2 N above F_d)."""
VELOCITY_BAND_N = 8.0
"""v_s integrates the force error only while it is within this [N]: integrating a larger one (a
10x stiffness drop loads 9 N over 3 mm) winds v_s to its bound, the force overshoots and
creeps back. 5 N cost the nonlinear re-contact after 0.5 s at 1e5 N/m its settling, 8 N lost
no target (worst of 5 seeds, every situation)."""

VELOCITY_QUIET_N = 0.25
"""v_s integrates the part of the force error beyond this [N] (2.5 times the noise's rms)
VELOCITY_EXCESS_GAIN times more: a surface moving under the pad holds the error out there, a
hold's noise stays within it. With v_s's gain (w_v) doubled on every error, the noise of
F_d = 2 N holds reached 5.4-5.7 % over F_d (4.6-4.9 % before; 4.94-4.98 % with the rule);
with the gain as it was, once the secant no longer read stale windows
(`_supervisor.SECANT_WINDOW_S`), a surface approaching at 5 mm/s on 3e4 N/m (nonlinear) was
2.04 N off F_d 0.2 s after it started, and a 0.3 mm, 1 Hz wave at F_d 3 N (linear) 1.16 N."""
VELOCITY_EXCESS_GAIN = 1.5
"""... (2 more, a surface receding at 5 mm/s on 3e4 N/m rang: 2.47 N, linear)."""


@njit(inline=True)
def velocity_error(e: float) -> float:
    """The force error [N] v_s integrates: e, and its part beyond the noise again, amplified."""
    quiet = min(max(e, -VELOCITY_QUIET_N), VELOCITY_QUIET_N)
    return e + VELOCITY_EXCESS_GAIN * (e - quiet)


MEASURED_VELOCITY_RAD_S = 40.0
"""Bandwidth of the surface's measured velocity y' - F' / k [rad/s] (the piston's speed less
the force's rate over the stiffness, `velocity_stiffness`: what the surface under the pad
does). A first-order filter on a difference; pulled towards unfiltered differences, v_s took
the force noise in as a velocity (sigma_F / k per sample, 40 times: 2 N holds at 3e4 N/m
overshot 5.2-5.4 %; a hold on 500 N/m had 0.048 N of steady-state error, 0.006 N before).
Filtered, the noise still costs the 2 N holds (worst of 5 seeds): 3.9-4.8 % at 3e4 N/m in the
table (2.9-5.0 % without the pull), 5.27 % at 2e4 N/m, nonlinear (3.82 %), and 5.32 % at 3e4 N/m
on seeds 5-9 (3.69 %). At 20 / 30 rad/s that hold is 4.45 / 4.83 %, but the 3 N wave below
misses (1.22 / 1.01 N); two stages at 80 rad/s (the same lag) met the holds and rang on the
wave (3.8 N): the piston's own speed, through a k that is off, closes a loop over the pull."""
SURFACE_PULL_RAD_S = 40.0
"""v_s is pulled at this rate [rad/s] towards that measured velocity. With the force error
alone, v_s integrates its way through each change of the surface's speed: on a 0.3 mm, 1 Hz
wave at 3e4 N/m the reference ran 35-50 um too deep as the surface slowed to its reversals
(the loop's lag y_e'' / (w_v w_i), w_v 10 and w_i ~30 rad/s): 1.25-1.66 N off F_d at F_d 3-30
N, nonlinear (0.73-0.91 N with the pull). A pull at 15 rad/s met neither that wave at F_d 3 N
(1.11 N) nor the holds below."""
PULL_BAND_N = 1.0
"""The pull works only while the setpoint stands and the force error is within this [N]: in a
loading (the setpoint shaped up from the force met) or a stiffness change F' / k_s is not the
surface's motion, k_s is off. Pulled there too, a 3e5 N/m hold (nonlinear, F_d 10) settled in
1.1-1.8 s (0.5-0.6 s without), x10 at 1000 N/m F_d 10 over 50 ms in 0.54 s (0.45 s), a 3000 ->
3e4 N/m ramp was 2.8 N off F_d (1.25 N) and a 250 Hz sensor on 3e5 N/m overshot 5.0 %
(3.5 %)."""


@njit(inline=True)
def velocity_stiffness(k_tracked: float, k_measured: float) -> float:
    """The stiffness [N/m] the measured velocity takes the force's change over.

    The stiffer of the secant k_measured and the supervisor's tracker's raw mean k_tracked
    (S_T_K, not the sd-gated `tracked_stiffness`: `track_stiffness` learns k from the piston's
    own motion, the surface's on a term of its own), whatever the tracker's sd.

    Each reads soft somewhere: the secant takes a moving surface's force change for the
    piston's (1.02e4 N/m on 3e4 N/m receding at 5 mm/s, where the tracker read 2.9e4), the
    tracker drifts soft on a wave (1.5e4 N/m on 3e4, where the secant was right) and its sd
    stays wide through a stiffness ramp (3000 -> 20000 N/m: 1.9e4 +- 0.8e4, the secant at
    6400). With F = k_e (y - y_e), y' - F' / k = (1 - k_e / k) y' + (k_e / k) y_e': a k r times
    too soft reads (1 - r) y' + r y_e' (r = 3 turns a receding surface around), r times too
    stiff (1 - 1/r) y' + y_e' / r, which never reads more than the two speeds. On the soft
    secant alone, receding at 5 mm/s on 3e4 N/m was 2.22 N off F_d (linear; 1.64 N with this);
    with the tracker only while its sd was within 25 %, else the secant, 3000 -> 20000 N/m over
    2 s was 1.07 N off F_d after it (0.80 N with this, 0.36 N without the pull).
    """
    return max(k_tracked, k_measured)


@njit(inline=True)
def measure_surface_velocity(s: np.ndarray, f: float, y: float, k: float, dt: float) -> None:
    """Filter the surface's velocity over the last sample into S_V_MEASURED [m/s].

    y - F / k is the surface's height when the stiffness k [N/m] is right: its change over the
    sample is the piston's less the force's over k (k's own changes do not enter).
    """
    dy_e = (y - s[S_Y_PREVIOUS]) - (f - s[S_F_MEASURED_PREVIOUS]) / k
    s[S_V_MEASURED] += MEASURED_VELOCITY_RAD_S * (dy_e - dt * s[S_V_MEASURED])


@njit(inline=True)
def surface_velocity_pull(s: np.ndarray, dt: float) -> float:
    """The change of v_s [m/s] over one sample towards the measured surface velocity."""
    return dt * SURFACE_PULL_RAD_S * (s[S_V_MEASURED] - s[S_V_S])


CARRIED_MAX_M_S = 0.01
"""At the force cap a piston carried back slower than this [m/s] moves with the surface (its
velocity is v_s); faster, it was thrown back by a stiffening and v_s holds (twice the 5 mm/s of
issue 10's moving surfaces)."""
TARGET_STIFFNESS_RATIO = 3.0
"""Eq. 25's target is taken with a stiffness at least the secant k_s over this: with k_e_hat far
softer than the surface (at its 200 N/m floor on 3e5 N/m, where it stays) y_d - y is the force
error over k_e_hat, 1500 times the surface's compliance, so the pull, clipped at trust / k_s,
was a relay on the force error's sign: the F_d = 2 N holds' force rms 0.06 -> 0.09 N at 3e5 N/m.
(Session 7 switched the pull off there instead: it lost the stiffenings it helps.)"""
SETPOINT_STILL_N_PER_S = 1.0
"""A setpoint changing slower than this [N/s] stands, for v_s (a shaped setpoint's tail; the
loop's lag behind 1 N/s is ~0.1 N, within the noise)."""
BRAKE_N_PER_S = 10.0
"""A brake on a moving setpoint (v_s integrating an error ahead of it) is at most this [N/s]
over k_s. The brake is for a force that overshoots a lagging sensor's reading: 3e5 N/m behind a
20 Hz low-pass winds 6-9 N/s. At a re-contact after a 10x stiffening threw the piston off, the
impact on the shaped setpoint (restarted from the force met) wound 28-30 N/s, which then held
the force 1-1.5 N under the setpoint for 0.3 s (nonlinear x10 at 3000 N/m, F_d 10: settled in
0.506 s, 0.402 s with the bound)."""


def build_adaptive_parameters(
    dt_s: float, adaptive: AdaptiveParams, impedance: ImpedanceParams
) -> np.ndarray:
    """The parameter vector of `adaptive_step` (the impedance gives normalise and k_ref)."""
    a = adaptive
    p = np.zeros(N_PARAMS)
    p[P_DT] = dt_s
    p[P_ETA1], p[P_ETA2] = a.eta1, a.eta2
    p[P_K_MIN], p[P_K_MAX] = a.min_stiffness_N_per_m, a.max_stiffness_N_per_m
    p[P_ANCHOR] = 1.0 if a.anchor_at_contact else 0.0
    p[P_NORMALISE] = 1.0 if impedance.normalise else 0.0
    p[P_K_REF] = impedance.reference_stiffness_N_per_m
    p[P_TRUST_N] = a.target_trust_N
    p[P_INTEGRAL_W] = a.integral_bandwidth_rad_s
    p[P_TRUST_W] = a.target_trust_rate_rad_s
    p[P_VELOCITY_W] = a.velocity_bandwidth_rad_s
    p[P_V_MAX] = a.max_surface_speed_m_s
    return p


@njit(inline=True)
def reset_adaptive(s: np.ndarray, k_hat0: float, y_hat0: float) -> None:
    """Initial estimates k_hat0 [N/m], y_hat0 [m] (origin y_0 = 0)."""
    s[:] = 0.0
    s[S_K_HAT] = k_hat0
    s[S_KY_HAT] = k_hat0 * y_hat0
    s[S_Y_D] = y_hat0


@njit(inline=True)
def surface_estimate(s: np.ndarray) -> float:
    """y_e_hat [m]."""
    return s[S_Y_0] + s[S_KY_HAT] / s[S_K_HAT]


@njit(inline=True)
def estimator_step(p: np.ndarray, s: np.ndarray, f: float, y: float, onset: bool) -> None:
    """Exact rank-one update of (k_e_hat, k_e_hat (y_e_hat - y_0)) over one sample."""
    if onset and p[P_ANCHOR] > 0.5:
        # Contact begins: the surface is here, whatever the estimate said before. The
        # regressor's origin moves here too, so that it varies as much as the data do.
        s[S_Y_0] = y
        s[S_KY_HAT] = -f
    k_hat = s[S_K_HAT]
    dy = y - s[S_Y_0]
    e = k_hat * dy - s[S_KY_HAT] - f  # F_hat - F, Eq. 26
    c = p[P_ETA1] * dy * dy + p[P_ETA2]
    gain = -math.expm1(-c * p[P_DT]) / c  # exact flow of phi' = -Pi^-1 h h^T phi over dt
    k_hat -= p[P_ETA1] * dy * e * gain
    s[S_KY_HAT] += p[P_ETA2] * e * gain
    s[S_K_HAT] = min(max(k_hat, p[P_K_MIN]), p[P_K_MAX])
    s[S_E_HAT] = e


@njit(inline=True)
def adaptive_step(
    p: np.ndarray,
    s: np.ndarray,
    pi: np.ndarray,
    si: np.ndarray,
    f_d: float,
    f_lagged: float,
    f: float,
    y: float,
    contact: bool,
    onset: bool,
    y_r_previous: float,
    k_measured: float,
    capped: bool,
    measured: bool,
    k_tracked: float,
) -> float:
    """One sample of the adaptive law: returns y_r [m] (pi, si: the impedance filter's).

    `k_measured` is the supervisor's secant stiffness [N/m], a measurement: it scales the
    force error wherever it moves the reference, so that no gain depends on k_e_hat.
    The error is taken against `f_lagged`, the setpoint lagged as the sensor lags the force
    (f_d without a lag); the setpoint's change is fed forward from f_d. `capped`: the
    supervisor cut the last valve command at its force cap (a measurement-side flag too).
    `measured`: the secant is measured in the present contact (not the supervisor's default).
    `k_tracked`: the mean of the supervisor's stiffness tracker [N/m] (`_supervisor.S_T_K`).
    """
    if contact:
        estimator_step(p, s, f, y, onset)
    k_hat = s[S_K_HAT]
    y_d = surface_estimate(s) + f_d / k_hat  # Eq. 25
    if contact and k_hat * TARGET_STIFFNESS_RATIO < k_measured:
        # Eq. 25 is y + (F_d - F_hat(y)) / k_hat, F_hat(y) = k_hat (y - y_e_hat) the
        # estimator's force here: the same error, over a stiffness no softer than k_s / ratio.
        f_hat = k_hat * (y - s[S_Y_0]) - s[S_KY_HAT]
        y_d = y + (f_d - f_hat) * TARGET_STIFFNESS_RATIO / k_measured
    s[S_Y_D] = y_d
    if onset:
        # The reference continues from where it was; the filter restarts at rest.
        s[S_Y_I] = y_r_previous
        s[S_V_S] = 0.0
        si[imp.S_Y_F] = 0.0
        si[imp.S_V_F] = 0.0
        s[S_F_PREVIOUS] = f_d
        s[S_Y_PREVIOUS] = y
        s[S_F_MEASURED_PREVIOUS] = f
        s[S_V_MEASURED] = 0.0
    e = f_lagged - f
    if contact:
        # Type-2 loop: the base moves at the surface's velocity v_s (integrated from the force
        # error) plus w_i times the normalised error, plus the setpoint's own change.
        w, dt = p[P_INTEGRAL_W], p[P_DT]
        df_d = f_d - s[S_F_PREVIOUS]  # the setpoint's change over the sample
        if measured:
            measure_surface_velocity(s, f, y, velocity_stiffness(k_tracked, k_measured), dt)
            v_max = p[P_V_MAX]
            s[S_V_MEASURED] = min(max(s[S_V_MEASURED], -v_max), v_max)
        else:
            # Over the supervisor's default stiffness (unmeasured, up to 100x soft) an impact
            # reads as a fast receding surface (+4.4 mm/s at a re-contact on 1e5 N/m over the
            # default 3000 N/m, which the pull then took into v_s a sample later).
            s[S_V_MEASURED] = 0.0
        if p[P_LOOP_SHARE] > 0.0:
            w = min(w, p[P_LOOP_SHARE] * p[P_LOOP_NUM] / (p[P_LOOP_DEN] + k_measured))
        if e < -WINDUP_N and s[S_Y_I] > y:
            # Pressing harder than asked with the base deeper than the piston: the surface
            # pushed the piston back (it stiffened or rose) faster than the base retreats.
            # The base goes back to the piston and v_s stops integrating, else both wind up
            # while the force stands at the supervisor's cap, and the force undershoots to
            # 0 once they unwind (a 10x stiffening on the nonlinear cylinder: 15 N at the
            # cap for 0.2 s, then a loss of contact).
            s[S_Y_I] = y
            if capped:
                # The valve is held at the force cap and the surface carries the piston back:
                # the piston's velocity is the surface's. Holding v_s there kept a surface
                # approaching at 5 mm/s at the cap (5.5 N over F_d) for as long as it moved:
                # the base, put back to the piston each sample, never led it by the inner
                # loop's ramp lag (3 v / p, 75 um at 5 mm/s).
                v_piston = (y - s[S_Y_PREVIOUS]) / dt
                if v_piston >= -CARRIED_MAX_M_S:
                    # (a piston that stands or goes deeper: no surface carries it, v_s = 0)
                    s[S_V_S] = max(min(v_piston, 0.0), -p[P_V_MAX])
                # Thrown back faster than a surface moves under the pad, it is a stiffening
                # (x10 over 50 ms: up to 26 mm/s): v_s holds. Taken as v_s, it reached its
                # -20 mm/s bound and stayed there once the cap let go (nonlinear x10 at
                # 3000 N/m over 50 ms, F_d 4: settled in 0.536 s, 0.481 s with the hold).
        elif (
            measured
            and abs(e) < VELOCITY_BAND_N
            and (abs(df_d) <= SETPOINT_STILL_N_PER_S * dt or df_d * e < 0.0)
        ):
            # v_s follows a surface that moves; a larger error is a transient (a loading, a
            # change of stiffness) that the proportional path takes. While the setpoint moves
            # (shaped after a contact or a step, a ramp) its change is fed forward and an
            # error behind it is the loop's lag: integrated, it wound v_s to its bound after a
            # contact (2000 N/m at 10 N: 5.9 % overshoot noise-free, 0.006 % without). An
            # error ahead of it (the force overshooting a lagging sensor's reading) is
            # integrated: it brakes (3e5 N/m behind a 20 Hz low-pass: 2.1 %, 8.3 % without).
            # Only once the secant is measured in this contact (its first 0.5 N): before, k_s
            # is the supervisor's default, up to 100x soft (a re-contact on 3e5 N/m after a
            # 10x stiffening wound v_s to -0.05 mm/s in 3 samples and the force stood 0.7-0.9 N
            # under F_d for 0.25 s; nonlinear x10 at 3e4 N/m, F_d 10: settled in 0.532 s,
            # 0.374 s with the rule).
            v_s = s[S_V_S] + dt * p[P_VELOCITY_W] * w * velocity_error(e) / k_measured
            if abs(df_d) <= SETPOINT_STILL_N_PER_S * dt and abs(e) <= PULL_BAND_N:
                # The surface's own velocity, measured: v_s need not integrate its way there.
                v_s += surface_velocity_pull(s, dt)
            if abs(df_d) > SETPOINT_STILL_N_PER_S * dt:
                # A brake (an error ahead of the moving setpoint) winds v_s, against the
                # setpoint's motion, to at most BRAKE_N_PER_S / k_s.
                brake = BRAKE_N_PER_S / k_measured
                if df_d > 0.0:
                    v_s = max(v_s, min(s[S_V_S], -brake))
                else:
                    v_s = min(v_s, max(s[S_V_S], brake))
            s[S_V_S] = min(max(v_s, -p[P_V_MAX]), p[P_V_MAX])
        base = s[S_Y_I] + dt * s[S_V_S] + (w * dt * e + f_d - s[S_F_PREVIOUS]) / k_measured
        # The estimates pull the base towards Eq. 25's target, by at most trust / k_s.
        band = p[P_TRUST_N] / k_measured
        base += p[P_DT] * p[P_TRUST_W] * min(max(y_d - base, -band), band)
        s[S_Y_I] = base
    s[S_F_PREVIOUS] = f_d
    s[S_Y_PREVIOUS] = y
    s[S_F_MEASURED_PREVIOUS] = f
    if not contact:
        # Out of contact the force says nothing: go on towards the surface; the supervisor
        # sets the speed and how far.
        s[S_Y_I] = y_r_previous
        s[S_V_S] = 0.0
        s[S_V_MEASURED] = 0.0
        si[imp.S_Y_F] = 0.0
        si[imp.S_V_F] = 0.0
        return y_r_previous + 1.0
    if p[P_NORMALISE] > 0.5:
        e *= p[P_K_REF] / k_measured
    return s[S_Y_I] + imp.impedance_filter_step(pi, si, e)
