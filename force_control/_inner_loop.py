"""The cylinder's inner position loop: a Luenberger observer and PVA state feedback.

Parameter layout `P_*` (`build_inner_loop_parameters`), state layout `S_*`. The gains place
the loop's three poles at -p for a fixed design stiffness k_0 of the contact (0 by default):
    K_a = (3 p M - f) / g,  K_v = (3 p^2 M - c - k_0) / g,  K_p = p^3 M / g.
They never use the estimate k_e_hat: with k_0 = 0 a stiffer contact only adds k_e to the s
term of M s^3 + 3 p M s^2 + (3 p^2 M + k_e) s + p^3 M, which stays Hurwitz for every k_e >= 0;
a gain scheduled on k_e_hat turns K_v negative (and the loop unstable) once the estimate is
stiffer than 3 p^2 M - c, which is what issue 10 measured.

The observer is a steady-state Kalman filter of (y, y', F_p, F_e) (`ForceController`'s
`build_observer`): each sample it is corrected with the measured position and force
(`observer_correct`), the command is computed from the corrected estimate, and it is predicted
with the command actually sent (`observer_predict`). The acceleration fed back is the
estimate's (F_p - f y' - F_e) / M. With the measured force as the observer's input and in that
acceleration (before session 7) the loop passed the sensor's noise into the pressure: 74 % of
it reached the contact force at 3e5 N/m (a gain of 2.5 at 10-20 Hz, where the position loop's
slow pole in stiff contact cannot pull it back); the filter weighs the force by its noise
against the position's and passes 46 % (linearised inner loop, `test_observer.py`; 14 % if
the position's noise were 0.1 um rather than the 3 um it is designed for).

Valve compensation (`valve_command`, when the cylinder's flow characteristic is known): the
loop is designed on F_p' = g U; the real valve's g depends on the sense of the flow and on the
chamber pressure (Eq. 3: the exhaust to the atmosphere at 10 N is 0.3 times the choked fill,
at 2 N 0.13) and on the chamber volume. The command is scaled by g / g(U, P_a, y), P_a from
the observer's pressure force, so that the design's g holds both ways; the factor is at most
`MAX_VALVE_FACTOR` (near the atmosphere the exhaust has nothing left to give).

Quiet observer: while the setpoint is below `P_QUIET_FORCE` (a few times the sensor's noise,
where that noise is a large share of the 5 % a hold may overshoot) on a contact measured at
least `P_QUIET_STIFFNESS` stiff (where the loop passes most of it) the correction uses a second
gain (`P_KO_QUIET`), designed for a slower contact-force drift: it trusts each force reading
less, so less of the sensor's noise reaches the pressure (`ControllerConfig.build_observer`).
Not in a storm (`track_storm`): once the force error, low-passed, has left a band of a few
times the noise (a stiffness change, a throw), the other gain corrects until the error has
been calm for a while, since the slower estimate would lag the change.

Friction feedforward (`friction_feedforward`, on a cylinder whose model states its Coulomb
friction F_c): the observer has no friction in it, so its pressure force is net of the
friction, and at each reversal of the piston the friction's swing of 2 F_c reaches the loop
only as a position error. The change of F_c in the direction the reference moves is added to
the command as the volts that give it in one sample, and left out of the observer's input.
"""

from __future__ import annotations

import math

import numpy as np

from force_control._jit import njit
from force_control.pneumatic_plant import GRAVITY_M_S2, ValveFlow

P_MASS = 0
P_DAMPING = 1
P_GAIN = 2
P_K_A = 3
P_K_V = 4
P_K_P = 5
P_U_LIMIT = 6
P_AO = 7  # observer A (4x4, row-major), then B (4: u), then the Kalman gain K (4x2: y, F)
P_BO = 23
P_KO = 27
P_STROKE = 35  # end stops at 0 and here [m]
P_COMPENSATE = 36  # 1: scale the command by the valve's flow characteristic
P_SUPPLY = 37  # [Pa]
P_ATMOSPHERE = 38  # [Pa]
P_AREA = 39  # A_a [m^2]
P_DEAD_VOLUME = 40  # [m^3]
P_KAPPA = 41  # heat capacity ratio
P_CRITICAL = 42  # critical pressure ratio
P_CHOKED = 43  # flow function, choked (per unit area, upstream pressure, sqrt(R T))
P_SUBSONIC = 44  # its subsonic coefficient
P_FILL_REFERENCE = 45  # fill flow per unit area / volume at the operating point
P_KO_QUIET = 46  # the quiet observer's Kalman gain (4x2), used while the setpoint is low
P_QUIET_FORCE = 54  # ... below this [N] (0: never)
P_QUIET_STIFFNESS = 55  # ... on a contact measured at least this stiff [N/m]
P_F_P_FLOOR = 56  # the least pressure force there is, with the flow characteristic [N]
P_CALM_ALPHA = 57  # the storm test's low-pass of the force error, per sample
P_STORM_BAND = 58  # a storm from when that error leaves this band [N] ...
P_CALM_BAND = 59  # ... until it has stayed within this one [N] ...
P_CALM_SAMPLES = 60  # ... for this many samples
P_FRICTION = 61  # the model's Coulomb friction F_c, fed forward [N] (0: none)
P_FRICTION_VOLTS = 62  # design volts that change the pressure force by 1 N in a sample [V/N]
P_FRICTION_ALPHA = 63  # the low-pass of the reference's speed, per sample
P_DT = 64  # [s]
N_PARAMS = 65

FRICTION_DEADBAND_M_S = 3.0e-4
"""The friction feedforward (`friction_feedforward`) gives nothing while the reference's speed,
low-passed, is below this [m/s] (its noise would dither the valve), ..."""
FRICTION_FULL_M_S = 1.0e-3
"""... and all of F_c from this speed on [m/s], linearly between."""
FRICTION_TIME_CONSTANT_S = 5.0e-3
"""The low-pass of the reference's speed the feedforward follows [s]."""

MAX_VALVE_FACTOR = 20.0
"""The valve compensation scales a command by at most this (near the atmosphere the exhaust
fades: at 8 the residual pressure crept the held piston 50 µm deeper in 10 s)."""

S_X1 = 0  # observed piston position [m], velocity [m/s], pressure force [N], contact force [N]
S_X2 = 1
S_X3 = 2
S_X4 = 3
S_U = 4  # last valve command [V]
S_E_CALM = 5  # the force error, low-passed [N]
S_N_CALM = 6  # samples it has been within the calm band
S_STORM = 7  # 1 from when it left the storm band until calm again
S_F_FRICTION = 8  # the friction force fed forward so far [N]
S_Y_R_LAST = 9  # the last sample's reference [m]
S_V_R = 10  # its speed, low-passed [m/s]
N_STATE = 11


def build_inner_loop_parameters(
    *,
    mass_kg: float,
    damping_N_s_per_m: float,
    stiffness_N_per_m: float,
    force_rate_gain_N_per_V_s: float,
    pole_rad_s: float,
    design_stiffness_N_per_m: float,
    valve_limit_V: float,
    observer_a: np.ndarray,
    observer_b: np.ndarray,
    observer_gain: np.ndarray,
    stroke_m: float,
    valve_flow: ValveFlow | None = None,
    quiet_gain: np.ndarray | None = None,
    quiet_force_N: float = 0.0,
    quiet_stiffness_N_per_m: float = 0.0,
    calm_alpha: float = 1.0,
    storm_band_N: float = math.inf,
    calm_band_N: float = 0.0,
    calm_samples: int = 0,
    coulomb_friction_N: float = 0.0,
    dt_s: float = 1e-3,
) -> np.ndarray:
    """The parameter vector of `inner_loop_step` (see the module docstring for the gains).

    `quiet_gain` (4x2; None: `observer_gain`) is the observer's gain while the setpoint is
    below `quiet_force_N` [N] on a contact at least `quiet_stiffness_N_per_m` [N/m] stiff
    (module docstring), except in a storm: from when the force error, low-passed by
    `calm_alpha` per sample, leaves `storm_band_N` [N] until it has stayed within
    `calm_band_N` [N] for `calm_samples` samples. `coulomb_friction_N` [N] (the model's, 0:
    none) is fed forward (`friction_feedforward`) at `dt_s` [s] a sample.
    """
    m, f, c, g, p = (
        mass_kg,
        damping_N_s_per_m,
        stiffness_N_per_m,
        force_rate_gain_N_per_V_s,
        pole_rad_s,
    )
    out = np.zeros(N_PARAMS)
    out[P_MASS], out[P_DAMPING], out[P_GAIN] = m, f, g
    out[P_K_A] = (3.0 * p * m - f) / g
    out[P_K_V] = (3.0 * p * p * m - c - design_stiffness_N_per_m) / g
    out[P_K_P] = p**3 * m / g
    out[P_U_LIMIT] = valve_limit_V
    out[P_AO : P_AO + 16] = observer_a.ravel()
    out[P_BO : P_BO + 4] = observer_b.ravel()
    out[P_KO : P_KO + 8] = observer_gain.ravel()
    out[P_STROKE] = stroke_m
    quiet = observer_gain if quiet_gain is None else quiet_gain
    out[P_KO_QUIET : P_KO_QUIET + 8] = quiet.ravel()
    out[P_QUIET_FORCE] = quiet_force_N
    out[P_QUIET_STIFFNESS] = quiet_stiffness_N_per_m
    out[P_CALM_ALPHA], out[P_STORM_BAND] = calm_alpha, storm_band_N
    out[P_CALM_BAND], out[P_CALM_SAMPLES] = calm_band_N, calm_samples
    out[P_FRICTION] = coulomb_friction_N
    out[P_FRICTION_VOLTS] = 1.0 / (force_rate_gain_N_per_V_s * dt_s)
    out[P_FRICTION_ALPHA] = -math.expm1(-dt_s / FRICTION_TIME_CONSTANT_S)
    out[P_DT] = dt_s
    if valve_flow is not None:
        v, k = valve_flow, valve_flow.heat_capacity_ratio
        out[P_COMPENSATE] = 1.0
        out[P_SUPPLY], out[P_ATMOSPHERE] = v.supply_pressure_Pa, v.atmosphere_Pa
        out[P_AREA], out[P_DEAD_VOLUME], out[P_KAPPA] = v.piston_area_m2, v.dead_volume_m3, k
        out[P_CRITICAL] = (2.0 / (k + 1.0)) ** (k / (k - 1.0))
        out[P_CHOKED] = math.sqrt(k * (2.0 / (k + 1.0)) ** ((k + 1.0) / (k - 1.0)))
        out[P_SUBSONIC] = math.sqrt(2.0 * k / (k - 1.0))
        volume = v.dead_volume_m3 + v.piston_area_m2 * v.operating_position_m
        fill = _flow(out, v.supply_pressure_Pa, v.operating_pressure_Pa)
        out[P_FILL_REFERENCE] = fill / volume
        # Chamber a at the atmosphere, net of the weight chamber b balances: M g (cos t - 1)
        # along an axis tilted by t, at least -M g.
        out[P_F_P_FLOOR] = -mass_kg * GRAVITY_M_S2
    return out


@njit(inline=True)
def _flow(p: np.ndarray, upstream: float, downstream: float) -> float:
    """Mass flow through a unit area from `upstream` to `downstream` [Pa] (Eq. 3, per sqrt(RT))."""
    if upstream <= downstream:
        return 0.0
    ratio = downstream / upstream
    if ratio <= p[P_CRITICAL]:
        return upstream * p[P_CHOKED]
    k = p[P_KAPPA]
    return (
        upstream
        * p[P_SUBSONIC]
        * math.sqrt(max(ratio ** (2.0 / k) - ratio ** ((k + 1.0) / k), 0.0))
    )


@njit(inline=True)
def reset_inner_loop(s: np.ndarray, y0: float) -> None:
    """At rest at y0 [m], no pressure force, no contact force."""
    s[:] = 0.0
    s[S_X1] = y0
    s[S_Y_R_LAST] = y0


@njit(inline=True)
def inner_loop_command(p: np.ndarray, s: np.ndarray, y_r: float, y: float) -> float:
    """Valve command [V] that drives the piston to y_r [m]; y [m] measured.

    The acceleration fed back is the observer's (F_p - f y' - F_e) / M (corrected with this
    sample's measurements by `observer_correct`), not one computed from the raw force.
    """
    x2, x3, x4 = s[S_X2], s[S_X3], s[S_X4]
    acceleration = (x3 - p[P_DAMPING] * x2 - x4) / p[P_MASS]
    u = p[P_K_P] * (y_r - y) - p[P_K_V] * x2 - p[P_K_A] * acceleration
    return min(max(u, -p[P_U_LIMIT]), p[P_U_LIMIT])


@njit(inline=True)
def friction_feedforward(p: np.ndarray, s: np.ndarray, y_r: float, contact: bool) -> float:
    """Design volts [V] that move the pressure force by this sample's change of the friction.

    The model's Coulomb friction F_c opposes the piston's motion, which follows the reference
    y_r [m]: nothing while its speed (low-passed) is below `FRICTION_DEADBAND_M_S`, all of F_c
    from `FRICTION_FULL_M_S`. At each reversal the friction swings by 2 F_c, which the feedback
    only answers once the force error has grown (a sine-moving surface, 1 N of friction: the
    piston stuck at each reversal). These volts give the pressure the swing in one sample.
    The observer is predicted without them (`observer_predict`): its pressure force is net of
    the friction, and the two changes cancel there. The reference, not the observer's
    velocity: fed forward from the piston's own speed, the friction's slope (about 1430 N s/m
    here) undid the loop's damping, and the piston hunted at every reversal.

    Only in `contact` (the supervisor's flag), from a reference at rest when it starts: the
    approach's +F_c, then its reversal at the impact, kicked a stiff surface's loading (3e5
    N/m behind a 20 Hz filter: overshoot 2 -> 42 %). The reference's jump back to the piston
    in the contact's first sample still reads as motion: one -F_c kick that decays within
    the low-pass (it lowers the impact: 3e5 N/m at F_d 2 without the loading rule, 2.57 ->
    2.34 N).
    """
    f_c = p[P_FRICTION]
    if f_c <= 0.0:
        return 0.0
    if not contact:
        s[S_Y_R_LAST], s[S_V_R] = y_r, 0.0
    rate = (y_r - s[S_Y_R_LAST]) / p[P_DT]
    s[S_Y_R_LAST] = y_r
    s[S_V_R] += p[P_FRICTION_ALPHA] * (rate - s[S_V_R])
    v = s[S_V_R]
    share = (abs(v) - FRICTION_DEADBAND_M_S) / (FRICTION_FULL_M_S - FRICTION_DEADBAND_M_S)
    friction = math.copysign(f_c * min(max(share, 0.0), 1.0), v)
    change = friction - s[S_F_FRICTION]
    s[S_F_FRICTION] = friction
    return change * p[P_FRICTION_VOLTS]


@njit(inline=True)
def valve_command(p: np.ndarray, s: np.ndarray, u: float, y: float) -> tuple[float, float]:
    """The design's command u [V] -> (volts sent to the valve, the design command they give).

    Without a flow characteristic both are u. With one, u is scaled by g / g(sense, P_a, y)
    (module docstring) and clipped to the valve's range; the second value is what the sent
    volts give in the design's terms, for the observer.
    """
    if p[P_COMPENSATE] < 0.5 or u == 0.0:
        return u, u
    chamber = p[P_ATMOSPHERE] + max(s[S_X3], 0.0) / p[P_AREA]
    flow = _flow(p, p[P_SUPPLY], chamber) if u > 0.0 else _flow(p, chamber, p[P_ATMOSPHERE])
    volume = p[P_DEAD_VOLUME] + p[P_AREA] * min(max(y, 0.0), p[P_STROKE])
    gain = flow / volume / p[P_FILL_REFERENCE]  # g(sense, P_a, y) / g
    factor = MAX_VALVE_FACTOR if gain * MAX_VALVE_FACTOR <= 1.0 else 1.0 / gain
    sent = min(max(u * factor, -p[P_U_LIMIT]), p[P_U_LIMIT])
    return sent, sent / factor


@njit(inline=True)
def track_storm(p: np.ndarray, s: np.ndarray, error: float, contact: bool) -> None:
    """Low-pass the force error [N]; a storm from when it leaves the storm band until calm.

    Calm: within the calm band for `P_CALM_SAMPLES` samples. A new contact starts calm.
    """
    if not contact:
        s[S_E_CALM], s[S_N_CALM], s[S_STORM] = 0.0, 0.0, 0.0
        return
    s[S_E_CALM] += p[P_CALM_ALPHA] * (error - s[S_E_CALM])
    e = abs(s[S_E_CALM])
    s[S_N_CALM] = s[S_N_CALM] + 1.0 if e < p[P_CALM_BAND] else 0.0
    if e > p[P_STORM_BAND]:
        s[S_STORM] = 1.0
    elif s[S_N_CALM] >= p[P_CALM_SAMPLES]:
        s[S_STORM] = 0.0


@njit(inline=True)
def is_quiet(p: np.ndarray, s: np.ndarray, f_d: float, contact: bool, k_s: float) -> bool:
    """Whether the observer corrects with its quiet gain (module docstring).

    Args:
        p: The inner loop's parameters.
        s: Its state (the storm flag, `track_storm`).
        f_d: The setpoint, not shaped [N].
        contact: The supervisor's contact flag.
        k_s: The supervisor's measured secant stiffness [N/m].
    """
    return contact and f_d < p[P_QUIET_FORCE] and k_s >= p[P_QUIET_STIFFNESS] and s[S_STORM] < 0.5


@njit(inline=True)
def observer_correct(
    p: np.ndarray, s: np.ndarray, y: float, f: float, free: bool, quiet: bool
) -> None:
    """Correct the predicted state with this sample's position y [m] and force f [N].

    `quiet`: with the quiet observer's gain (`is_quiet`).

    `free`: the contact force is known to be the measured one (the supervisor holds after a
    lift-off: no surface under the pad). The estimate takes it before the correction, so that
    the force's fall is not also read as a fall of the pressure force, whose estimate vents the
    chamber (nonlinear, 0.02 s lift-off at 3e5 N/m: re-contact 8.25 N over F_d, 3.93 with it).
    """
    r_y = y - s[S_X1]
    r_f = 0.0 if free else f - s[S_X4]
    k = P_KO_QUIET if quiet else P_KO
    for i in range(4):
        s[S_X1 + i] += p[k + 2 * i] * r_y + p[k + 2 * i + 1] * r_f
    if free:
        s[S_X4] = f


@njit(inline=True)
def observer_predict(p: np.ndarray, s: np.ndarray, u: float, y: float, f: float) -> None:
    """Predict the observer for the next sample from the command u [V] actually sent.

    On an end stop (y [m] measured there) the prediction is bounded by the force f [N]
    measured this sample, after this sample's command: bounded before it, a lift-off from
    the top stop (the surface held the pad there, 13.5 N) left the pressure force's estimate
    at the fallen force, and the supervisor had nothing to vent (nonlinear re-contact 18.3 N
    at F_d 10 N, review of session 7; 14.1 N bounded after). A prediction through a stop
    stops there, and the pressure force is never predicted under `P_F_P_FLOOR` (the chamber
    at the atmosphere, on a cylinder whose valve flow is known).
    """
    s[S_U] = u
    x1, x2, x3, x4 = s[S_X1], s[S_X2], s[S_X3], s[S_X4]
    a, b = P_AO, P_BO
    n1 = p[a] * x1 + p[a + 1] * x2 + p[a + 2] * x3 + p[a + 3] * x4 + p[b] * u
    n2 = p[a + 4] * x1 + p[a + 5] * x2 + p[a + 6] * x3 + p[a + 7] * x4 + p[b + 1] * u
    n3 = p[a + 8] * x1 + p[a + 9] * x2 + p[a + 10] * x3 + p[a + 11] * x4 + p[b + 2] * u
    n4 = p[a + 12] * x1 + p[a + 13] * x2 + p[a + 14] * x3 + p[a + 15] * x4 + p[b + 3] * u
    if y <= 0.0:
        # On the top stop the stop's force is unmodelled: the piston rests there with the
        # pressure force at most the contact force, not where the model's prediction drifts.
        n1, n2, n3, n4 = 0.0, max(n2, 0.0), min(n3, f), f
    elif y >= p[P_STROKE]:
        n1, n2, n3, n4 = p[P_STROKE], min(n2, 0.0), max(n3, f), f
    elif n1 < 0.0:
        # Predicted through a stop: the piston stops there. A piston thrown up at 2 m/s
        # (3000 -> 3e5 N/m at F_d 20) is never measured exactly at the stop: the estimate
        # kept -1.9 m/s, its pressure force swung from +645 to -195 N and the loop filled
        # the chamber to 378 kPa (re-contact at 113 N, 48 N with this).
        n1, n2 = 0.0, max(n2, 0.0)
    elif n1 > p[P_STROKE]:
        n1, n2 = p[P_STROKE], min(n2, 0.0)
    # A real chamber vents to the atmosphere, no lower: the linear model's pressure force
    # falls as long as the exhaust is open (a full vent took it to -275 N, and the loop filled
    # the chamber to make up for it).
    if p[P_COMPENSATE] > 0.5:
        n3 = max(n3, p[P_F_P_FLOOR])
    s[S_X1], s[S_X2], s[S_X3], s[S_X4] = n1, n2, n3, n4
