"""The safety supervisor: its step kernels, wrapped around any force law.

Parameter layout `P_*` (`build_supervisor_parameters`), state layout `S_*`. It reads only
measurements (the filtered contact force F, the piston position y) and the cylinder model
(the observer's velocity v_hat and pressure force, the valve gain g, the chamber stiffness c);
never the law's estimates k_e_hat, y_e_hat. Two hooks:

`supervise_reference` limits the law's piston reference y_r:
- "do not press" (F_d below the contact threshold): never deeper than before nor than the
  piston, back off while the measured force says the pad touches; before the first contact
  go down to `clearance` above the expected contact;
- out of contact the reference deepens at most at the approach speed v_a (before the first
  contact, at the free speed while more than `clearance` above the expected contact), scaled
  by the setpoint asked for over the impact margin when that is less than one (the impact on
  the stiffest surface then peaks at half the setpoint) until a first touch is over; it stops
  while the piston lags by `lead`; after a loss of contact it holds the last position in
  contact (creeping impact margin / k_max deeper; after a lift-off not at all) for
  `search_delay`, then searches at most `search_extension` beyond it; a pad found still
  touching under the threshold (`detect_touch`) ends the hold at once; a piston more than
  `lead` behind the reference (thrown off) restarts it from where it is; a piston more than
  `lead` above where the contact was lost within THROW_WINDOW_S of the loss was thrown,
  whatever the loss looked like; after a throw the reference comes back to the hold no faster
  than the viscous friction could brake, and searches on from it at once, within the hold's
  time no deeper than (setpoint + margin) / the secant before the throw; a contact that
  faded out (neither) while the surface's recession rate was above its noise and the piston
  went deeper was lost to a surface receding faster than the loop followed: the search starts
  at once at that rate plus the measured impact speed (`faded_out`, `fade_search_speed`), and
  at the re-contact the secant before the loss is the start (re-measured after 0.5 N) and the
  rate, re-measured across the loss, starts the law's surface velocity;
- in contact it deepens at most at the contact speed and retreats at most four times as
  fast; while the valve bound below cuts the command it does not run ahead of the piston.

`observe_contact` keeps the contact state (with hysteresis) and the secant stiffness k_s the
law is scaled with: at the first onset F over the travel since the last sample with no force,
then Delta F / Delta y over the last force change of 0.5 N, then 2 N, in the same sense as the
motion, each re-measure within a factor SECANT_RATIO of the last, clamped to the stiffness
range; a force that falls while the piston goes deeper (a softer surface) sets it to at most
the default, but at most SECANT_RATIO softer, and measures again after 2 N. A re-measure's
window older than SECANT_WINDOW_S starts again without a value (a hold's creep is no
stiffness), and a force that rises at once with the piston still or pushed back (the tracker's
jump) reads SECANT_RATIO stiffer, at most once in STIFFER_JUMP_GAP_S. A stiffness
tracker (`track_stiffness`: a Kalman filter of the stiffness and of the force change the
surface makes, from the piston's own motion) bounds every softer reading once it knows the
stiffness (a receding surface reads as softer), and a force that falls at once with the piston
still is a softer surface whichever way the piston was seen to move. A retreat (force and
piston both back) never reads softer while the force is not RETREAT_UNDER_N under the setpoint:
a surface that stiffens or approaches follows the piston up. It is measured, not
estimated, and it plays no part in any bound.

`supervise_valve` bounds the valve command so that the pressure force F_p (the observer's,
from the measured position and force) obeys F_p' <= lambda (F_cap - F_p), F_cap the smaller
of F_max less a guard and the setpoint plus the impact margin (cylinder model: F_p' = g U -
c y'): at rest F = F_p, so the force cannot be driven past the cap, whatever the law asks;
an environment that jumps stiffer or rises faster than anything can move pushes the piston
back, and the force falls to F_p <= F_cap within half a period of the contact's mass-spring
oscillation. While holding after a lift-off (the force fell at once from twice the contact
threshold: the surface left the pad) it also vents the pressure force to the measured one
within a sample and, with the piston at or beyond the hold, never fills: the pressure that
pressed on the surface would throw the piston deeper (30 um at 10 N on the nonlinear
cylinder, whose exhaust cannot pull it back), and a surface back where it was meets the
piston wherever it went, 9 N above the setpoint at 3e5 N/m. On that cylinder a piston measured
going up faster than the reference ever retreats (pushed off by a surface that jumped stiffer)
gets the full exhaust: the chamber it compresses on the way up would throw it back.

A first contact whose secant at the onset is at least M (IMPACT_SHAPE_RATIO w)^2 (w the
setpoint shaping's bandwidth) is an impact, loaded under the cap: until the shaped setpoint
(restarted from the force met) is within LOAD_DONE_N of the one asked for, F_cap is the shaped
setpoint while the measured force is above it, and the capped reference is put back to the
piston. The nonlinear cylinder meets the surface with the pressure force that moved it
against its Coulomb friction (0.92 N at 1.2 mm/s, which the observer, without friction,
reads as 0.1 N), and the inner loop's acceleration feedback fills against the impact's
deceleration: F_d = 2 N on 3e5 N/m peaked at 2.57 N 21 ms after the contact (2.34 N since the
inner loop feeds the friction forward; 2.00 N with the rule).

The approach speed is chosen so that an impact on the stiffest surface of the range stays
within a margin of the setpoint: a mass M at speed v on a spring k peaks at v sqrt(k M).
"""

from __future__ import annotations

import math

import numpy as np

from force_control._jit import njit
from force_control.pneumatic_plant import LinearPlant
from force_control.supervisor import SupervisorParams

P_DT = 0
P_F_MAX = 1  # force limit the supervisor holds [N]
P_CONTACT_N = 2
P_APPROACH_SPEED = 3  # [m/s]
P_LEAD = 4  # [m]
P_SEARCH_EXTENSION = 5  # [m]
P_SEARCH_DELAY = 6  # [s]
P_Y_MIN = 7
P_Y_MAX = 8
P_K_LOW = 9  # stiffness range the secant is clamped to [N/m]
P_K_HIGH = 10
P_LAMBDA = 11  # force-rate bound [1/s]
P_GAIN = 12  # valve gain g [N/(V s)]
P_CHAMBER = 13  # chamber stiffness c [N/m]
P_K_START = 15  # secant assumed until it is measured [N/m]
P_CONTACT_SPEED = 16  # in contact the reference moves at most this fast [m/s]
P_HOLD_CREEP = 17  # [m]
P_F_CAP = 18  # the pressure force is held under this [N]
P_MARGIN = 19  # ... and under the setpoint plus this [N]
P_EXPECTED = 20  # where the first contact is expected (-1: unknown) [m]
P_CLEARANCE = 21  # the approach speed holds from this far above it [m]
P_FREE_SPEED = 22  # the reference's speed above that [m/s]
P_BACK_OFF = 14  # "do not press": reference this far above the piston while touching [m]
P_TOUCH_N = 23  # before the first contact, a mean force above this: the pad rests on a surface [N]
P_TOUCH_ALPHA = 24  # that mean's low-pass coefficient per sample
P_VENT_RATE = 25  # after a lift-off, F_p' <= this times (F - F_p) (0: off) [1/s]
P_LIFT_OFF_N = 26  # a contact lost from at least this force at once is a lift-off [N]
P_TRACK_ALPHA = 27  # the stiffness tracker's low-pass coefficient per sample
P_SENSOR_LAG = 28  # the sensor's lag as a first-order coefficient per sample (1: none)
P_TRACK_NOISE = 29  # variance of the low-passed force's change per sample [N^2]
P_TRACK_Q_K = 30  # its stiffness's drift per sample, relative, as a variance
P_TRACK_Q_C = 31  # its surface term's drift per sample [N^2]
P_TRACK_U_MIN = 32  # the piston's own motion it learns k from: a step off the mean [m]
P_TRACK_U_ALPHA = 33  # that mean's low-pass coefficient per sample
P_BRAKE_RATE = 34  # f / M: the rate at which the viscous friction alone stops the piston [1/s]
P_THROW_SPEED = 35  # a piston going up faster than this is thrown: full exhaust (0: off) [m/s]
P_LOAD_K = 36  # a first contact met at least this stiff is loaded under the cap (0: never) [N/m]
P_TOUCH_DRIFT_N = 37  # the touch test's reference: half the lightest touch it is for [N]
P_TOUCH_ALARM_N = 38  # ... and its alarm on the cumulative sum [N per sample, summed]
P_TOUCH_SKIP_S = 39  # ... which counts from this long after the loss [s]
P_VENT_FULL = 40  # 1: a stiffening is vented with the full exhaust (the real cylinder's valve)
# A receding surface (`track_recession`, a fading loss):
P_RECEDE_ALPHA = 41  # the recession rate's low-pass coefficient per sample
P_RECEDE_NOISE = 42  # its noise from the force's: sd [N/s], divided by the secant [N/m]
N_PARAMS = 43

TOUCH_TIME_S = 0.05
"""Time constant of the mean force out of contact; it counts from twice this after the loss."""

S_CONTACT = 0  # 1 in contact
S_EVER = 1  # 1 after the first contact
S_Y_LAST = 2  # last piston position in contact [m]
S_Y_ONSET = 3  # piston position and force where the present contact began
S_F_ONSET = 4
S_T_LOST = 5  # time since the contact was lost [s]
S_Y_R = 6  # last reference sent [m]
S_K_SECANT = 7  # measured secant stiffness [N/m]
S_SECANT_SET = 8  # 1 once measured in the present contact
S_CAPPED = 9  # 1 when the last valve command was cut by the force cap
S_F_MEAN = 10  # before the first contact: mean force [N]
S_Y_BEFORE = 11  # piston position and force of the sample before the last in contact
S_F_BEFORE = 12
S_F_LAST = 13  # force at S_Y_LAST [N]
S_Y_FREE = 14  # before the first contact: last piston position with no force measured [m]
S_LIFTED = 15  # 1 when the last contact ended in a lift-off (the force fell at once)
S_HOLDING = 16  # 1 while holding after a lift-off (before the search)
S_T_F = 17  # the stiffness tracker (`track_stiffness`): low-passed force [N], lagged and
S_T_Y_LAG = 18  # low-passed piston position [m], its stiffness k [N/m] and surface term c
S_T_Y = 19  # [N per sample], and their covariance P (kk, kc, cc)
S_T_K = 20
S_T_C = 21
S_T_P_KK = 22
S_T_P_KC = 23
S_T_P_CC = 24
S_T_U = 25  # the piston's mean step per sample [m]
S_THROWN = 26  # 1 when the last contact ended in a throw (a surface that jumped stiffer)
S_Y_PREV = 27  # the piston position measured the sample before [m]
S_LOADING = 28  # 1 while a first contact loads the shaped setpoint
S_VENTING = 29  # 1 while a stiffening is vented (supervise_valve)
S_TOUCH_SUM = 30  # the touch test's cumulative sum since the loss (`detect_touch`) [N]
S_TOUCHING = 31  # 1 once it found the pad still touching (until the next contact)
S_T_SOFTER = 32  # time since the secant was last lowered in this contact [s]
S_T_WINDOW = 33  # age of the secant's present window [s]
S_T_STIFFER = 34  # time since a jump last read the secant stiffer [s]
S_F_D = 35  # the (shaped) setpoint of the last sample (`supervise_reference`) [N]
S_T_VENT = 36  # time since the present stiffening vent began [s]
# A receding surface (`track_recession`, a fading loss):
S_V_RECEDE = 37  # in contact: the surface's recession rate, low-passed [m/s]
S_V_FOLLOW = 38  # ... and the piston's own speed, low-passed alike [m/s]
S_FADED = 39  # 1 when the last contact faded out on a receding surface the piston followed
S_RESUMED = 40  # 1 in a contact that began after such a fade (`resumed_surface_velocity`)
N_STATE = 41

LIFT_OFF_SHARE = 2.0
"""A contact that ends from a force of at least this times the contact threshold (to under half
the threshold, in one sample) ended in a lift-off: the surface left the pad. A force that
fades through the threshold (a pad that still touches a surface that went softer) is not."""
SECANT_RATIO = 3.0
"""In contact a re-measured secant is at most this factor from the last one (the first one at
an onset is not limited), and a softer surface sets it at most this factor softer: a surface
that moves under the pad changes the force with the piston nearly still, which one window read
as k_max (approaching) or as a softer surface (receding). A 10x change takes three windows."""

TRACK_CUTOFF_HZ = 30.0
"""The stiffness tracker low-passes the force and the piston position at this cutoff: the force
noise's change per sample falls by ~30x, the contact's transients (10-20 Hz) pass."""
TRACK_DRIFT_PER_SQRT_S = 1.0
"""The tracked stiffness may drift by this share per square root of a second (relative)."""
TRACK_SURFACE_TIME_S = 0.1
"""The surface term c drifts by the force noise's change per sample in this time (a surface
that starts or stops moving, or a stiffness ramp). Faster (10 ms, 0.2 ms) it took every change
of the force and the tracker never knew k; slower, a surface that starts moving is read as a
change of k while the piston answers it."""
TRACK_MOTION_M_S = 2.0e-4
"""k is learned only from samples whose piston speed differs from its mean (time constant
TRACK_SURFACE_TIME_S) by more than this [m/s]: the piston's small moves in answer to the force
noise correlate with it (the loop moves the piston because of the noise), which pulled k down,
30000 N/m to 4000 N/m over 1.5 s of a still contact."""
TRACK_BOUND_SD = 2.0
"""A softer reading is bounded by the tracked stiffness less this many standard deviations:
k/c are told apart only by the piston's changes of speed, and after a x0.1 ramp over 50 ms
the tracker still held 9800 +- 2300 N/m (the piston going in at a steady 5 mm/s); bounded by
it, the right reading (3500 N/m) was held off, and the force settled in 0.508 s."""
TRACK_GATE = 4.0
"""An innovation beyond this many of its standard deviations is a jump the piston did not
make ..."""
TRACK_JUMP_N = 1.0
"""... if the force also stands this far [N] from its low-pass (10x the noise's rms): noise alone
passed the gate a few times a second. Taken by the surface term, and, with the piston still and
the force falling, as a softer surface."""
RAISE_RATIO = 1.3
"""The tracked stiffness raises the secant only when its lower bound is this many times stiffer
(the loop rings from about 3x; a margin, so that it does not chatter) ..."""
RAISE_HOLDOFF_S = 1.0
"""... and not within this time [s] of the onset or of a softer reading: the tracker's estimate
is older than the reading (after a x0.1 ramp over 50 ms it still held 9800 +- 2300 N/m on
3500 N/m; raised, the force settled in 0.68 s instead of 0.40 s). Without the wait a 2x bound
was needed, and it held the secant at half the truth on the board/aluminium crossings (a 2 N
ringing that the raise left)."""
TRACK_SHARE = 0.25
"""The tracked stiffness bounds softer readings once its standard deviation is under this share
of it."""
TRACK_NOISE_SHARE = 10.0
"""The tracker takes the low-passed force's change per sample as this many times noisier than
white noise through the low-pass would be: those changes are correlated from sample to sample,
and taken as white the filter claimed k within 4 % while it scattered by 30 %."""
TRACK_NOISE_FLOOR_N = 0.01
"""The tracker assumes at least this force noise [N] (rms), for noise-free runs."""

SECANT_WINDOW_S = 0.2
"""A re-measure's window (2 N) older than this [s] restarts, without a value, from the present
sample: a window kept open through a hold mixes the hold's slow creep with what comes after.
A surface that started approaching at 2 mm/s on 3e4 N/m read 3x stiffer from a window opened
1.5 s before (the piston still 5 um deeper than then, the force 2 N higher): the law's gain
went 3x too low, 2.85 N off F_d. A 20 N/s setpoint ramp changes the force by 2 N in 0.1 s."""

RETREAT_UNDER_N = 1.0
"""A retreat reads the secant softer only with the force this far [N] under the setpoint (10x
the noise's rms; `retreat_reading`)."""

STIFFER_JUMP_GAP_S = 0.05
"""A force that rose at once reads the secant stiffer at most once in this time [s]: the tracker
restarts at each jump, and a force rising 3 N in 10 ms (a surface that rose under the still
piston) passed its gate every few samples, 27 times stiffer, past the ratio."""

LOAD_DONE_N = 0.1
"""A first contact is loaded under the cap until the shaped setpoint is within this [N] of
the setpoint asked for (or the contact is lost for longer than TOUCH_TIME_S)."""
IMPACT_SHAPE_RATIO = 6.0
"""A first contact is an impact, loaded under the cap, when the contact's natural frequency
sqrt(k_s / M) (k_s the secant at the onset) is at least this times the setpoint shaping's
bandwidth: 5.4e4 N/m at 25 rad/s and 2.4 kg. The impact is then over before the shaped
setpoint has moved; on softer surfaces the pressure force must lead the force to move the
piston in, and the cap held it back (500 N/m, F_d 10 N: settled in 1.16 s, 0.94 s without)."""

EXTRAPOLATE_N = 2.0
"""A contact lost while the force fell by more than this in its last sample (a surface that
jumped stiffer throws the piston off) is held where the last two samples put a force of the
impact margin, not where the piston last was, deep in the stiffer surface."""

THROW_SHARE = 1.5
"""The throw speed (`SupervisorParams.throw_speed_m_s`, 0.3 m/s) is at least this times the
reference's fastest retreat (4 times the contact speed): a piston that goes up faster is pushed
by the surface, and on a cylinder whose valve flow is known the valve then exhausts fully. The
chamber the piston compresses on its way up (a pad thrown from 22 mm to the top stop: 229 ->
384 kPa) otherwise throws it back onto the surface faster than anything can brake it (2000 ->
3e5 N/m at F_d 40: 101 N)."""

THROW_NOISE_SD = 6.0 * math.sqrt(2.0)
"""... and at least this times the position noise per sample (the difference of two noisy
readings: 20 um of noise at 5 kHz fired it 240 times in a hold, review of session 9)."""

THROW_WINDOW_S = 0.05
"""A throw is told in contact or within this after its loss (the flight to the top stop takes
about 5 ms), never out of contact (a reset to the wrong position read as one): by the valve
(a piston going up faster than the throw speed) and by the reference (a piston more than the
lead above where the contact was lost: a loss taken for a lift-off was a throw)."""

BRAKE_SHARE = 0.5
"""After a throw the reference comes back to the hold at most at this share of the speed the
viscous friction alone brakes within the distance left, (f / M) d (the approach speed at
least): the real cylinder's exhaust cannot pull a piston back, nothing brakes it harder."""

TOUCH_LIGHTEST_N = 0.02
"""The lightest touch the touch test is for [N]: a surface 100x softer at F_d 2 N (the pad,
still, then presses it with F_d / 100). Its reference is half of it."""
TOUCH_FALSE_ALARM = 16.0
"""The touch test's alarm h on its sum is this times sigma^2 / (2 kappa) (sigma the force noise
per sample, kappa the reference): with nothing touching it alarms once per ~exp(16) / (2
(kappa / sigma)^2) samples (Siegmund), 4e8 at 0.1 N of noise: 2e-5 per 10 s hold, where a false
alarm sends the piston deeper under a surface that comes back. It finds 0.04 N in ~0.27 s,
0.1 N in 0.09 s, 0.3 N in 0.03 s."""
TOUCH_SKIP_S = 0.01
"""The touch test counts from this long after the loss (and 7 of the sensor's lags): the
force's own fall (a low-passed sensor's tail) is not a touch."""
TOUCH_SKIP_LAGS = 7.0

STIFFENING_RATE_N_PER_S = 1000.0
"""A contact force above the cap that rose faster than this over the last sample, with the
piston pushed up, is a surface that stiffened under the pad (x10 over 50 ms: 1800-4500 N/s at
F_d 10-25 N; a surface approaching at 5 mm/s on 3e4 N/m: 150 N/s; 7 times the one-sample
difference of 0.1 N of noise): the chamber is vented (supervise_valve)."""

FAST_STIFFENING_RATE_N_PER_S = 2000.0
"""... and one rising faster than this is vented a sample early, once it will be above the cap
by the next sample (x10 over 50 ms at F_d 25 N: 4500 N/s; a surface approaching at 5 mm/s on
3e5 N/m: 1500 N/s, which a vent throws off)."""

VENT_FULL_S = 5.0e-3
"""On the real cylinder a stiffening vented from under the cap (a sample early) gets the full
exhaust for this long while the force still rises (`supervise_valve`): its observer reads the
chamber empty a sample after the vent begins, when 6 N are left (10^4 -> 10^5 N/m over 50 ms at
25 N), and the vent bound then asks for a trickle. There the early start took the peak from
57.4 to 55.4 N, the full exhaust to 54.1 N. For as long as the force rises (20 ms on 3000 ->
3e4 N/m, a throw) it kept chamber a at the atmosphere while the surface threw the piston,
which flew to the top stop: settled 0.42 -> 0.51 s (bound 0.5). A vent that begins above the
cap (an instant jump: its peak is over) does not get it: x10 at once at 3e4 N/m, F_d 4 N,
settled 0.14 -> 0.37 s with it (the review of session 13)."""


RECEDE_TIME_S = 0.02
"""Time constant of the recession rate and the piston's speed in contact (`track_recession`):
a surface that starts receding at 2 mm/s under F_d 2 N on 3e4 N/m (67 um of compression)
fades the force out within ~35 ms, and the rate must be read by then."""
RECEDE_SD = 4.0
"""A contact faded on a receding surface only if its recession rate is above this many of the
rate's standard deviations from the force noise (sigma_F / k_s through the low-pass) ..."""
RECEDE_MIN_M_S = 5.0e-4
"""... and above this [m/s], with the piston going deeper (it followed the surface)."""


def build_supervisor_parameters(
    dt_s: float,
    supervisor: SupervisorParams,
    model: LinearPlant,
    *,
    force_limit_N: float,
    contact_threshold_N: float,
    stroke_m: float,
    start_stiffness_N_per_m: float,
    sensor_lag: float = 1.0,
    force_noise_rms_N: float = 0.0,
    setpoint_bandwidth_rad_s: float = 0.0,
    position_noise_rms_m: float = 0.0,
) -> np.ndarray:
    """The parameter vector of the supervisor's kernels (`model`: the cylinder designed on).

    `sensor_lag` is the sensor's lag as a first-order coefficient per sample (1: none), and
    `force_noise_rms_N` its noise [N]: the stiffness tracker lags the piston position alike.
    `setpoint_bandwidth_rad_s` is the bandwidth w of the setpoint's shaping, restarted at a
    contact from the force met (0: not restarted; no first contact is loaded under the cap).
    `position_noise_rms_m` is the piston position's noise designed for [m] (THROW_NOISE_SD).
    """
    sup = supervisor
    p = np.zeros(N_PARAMS)
    p[P_DT] = dt_s
    p[P_F_MAX] = force_limit_N
    p[P_CONTACT_N] = contact_threshold_N
    p[P_APPROACH_SPEED] = sup.resolve_approach_speed_m_s(model.mass_kg)
    p[P_LEAD] = sup.lead_m
    p[P_SEARCH_EXTENSION] = stroke_m if sup.search_extension_m is None else sup.search_extension_m
    p[P_SEARCH_DELAY] = sup.search_delay_s
    p[P_Y_MIN], p[P_Y_MAX] = 0.0, stroke_m
    p[P_K_LOW], p[P_K_HIGH] = sup.min_stiffness_N_per_m, sup.max_stiffness_N_per_m
    p[P_K_START] = start_stiffness_N_per_m
    p[P_HOLD_CREEP] = sup.impact_margin_N / p[P_K_HIGH]
    p[P_F_CAP] = force_limit_N - sup.guard_N
    p[P_MARGIN] = sup.impact_margin_N
    p[P_EXPECTED] = -1.0 if sup.expected_contact_m is None else sup.expected_contact_m
    p[P_CLEARANCE] = sup.clearance_m
    p[P_FREE_SPEED] = sup.free_speed_m_s
    p[P_LAMBDA] = sup.force_rate_bound_1_per_s
    p[P_GAIN] = model.force_rate_gain_N_per_V_s
    p[P_CHAMBER] = model.stiffness_N_per_m
    p[P_BACK_OFF] = sup.back_off_m
    p[P_CONTACT_SPEED] = sup.contact_speed_m_s
    p[P_TOUCH_N] = sup.touch_N
    p[P_TOUCH_ALPHA] = -np.expm1(-dt_s / TOUCH_TIME_S)
    p[P_VENT_RATE] = 1.0 / dt_s
    p[P_LIFT_OFF_N] = LIFT_OFF_SHARE * contact_threshold_N
    alpha = -np.expm1(-2.0 * np.pi * TRACK_CUTOFF_HZ * dt_s)
    p[P_TRACK_ALPHA] = alpha
    p[P_SENSOR_LAG] = sensor_lag
    sigma = max(force_noise_rms_N, TRACK_NOISE_FLOOR_N)
    p[P_TRACK_NOISE] = TRACK_NOISE_SHARE * (alpha * sigma) ** 2 * 2.0 / (2.0 - alpha)
    p[P_TRACK_Q_K] = TRACK_DRIFT_PER_SQRT_S**2 * dt_s
    p[P_TRACK_Q_C] = p[P_TRACK_NOISE] * dt_s / TRACK_SURFACE_TIME_S
    p[P_TRACK_U_MIN] = TRACK_MOTION_M_S * dt_s
    p[P_TRACK_U_ALPHA] = -np.expm1(-dt_s / TRACK_SURFACE_TIME_S)
    p[P_BRAKE_RATE] = model.damping_N_s_per_m / model.mass_kg
    if model.valve_flow is not None:  # the real cylinder: its exhaust cannot pull
        retreat = THROW_SHARE * 4.0 * sup.contact_speed_m_s
        noise = THROW_NOISE_SD * position_noise_rms_m / dt_s
        p[P_THROW_SPEED] = max(sup.throw_speed_m_s, retreat, noise)
        p[P_VENT_FULL] = 1.0
    p[P_LOAD_K] = model.mass_kg * (IMPACT_SHAPE_RATIO * setpoint_bandwidth_rad_s) ** 2
    build_touch_test(p, dt_s, sensor_lag, force_noise_rms_N)
    build_recession(p, dt_s, force_noise_rms_N)
    return p


def build_recession(p: np.ndarray, dt_s: float, noise_rms_N: float) -> None:
    """The recession rate's low-pass and its noise into p (`track_recession`).

    The low-passed per-sample difference of white noise sigma has the standard deviation
    alpha sigma sqrt(2 / (2 - alpha)) / dt (alpha the low-pass coefficient per sample).
    """
    alpha = -math.expm1(-dt_s / RECEDE_TIME_S)
    sigma = max(noise_rms_N, TRACK_NOISE_FLOOR_N)
    p[P_RECEDE_ALPHA] = alpha
    p[P_RECEDE_NOISE] = alpha * sigma * math.sqrt(2.0 / (2.0 - alpha)) / dt_s


def build_touch_test(p: np.ndarray, dt_s: float, sensor_lag: float, noise_rms_N: float) -> None:
    """The touch test's reference, alarm and start into p (`detect_touch`).

    The sensor's lag (first-order coefficient per sample, 1: none) makes the samples'
    noise correlated: the sum's variance grows by 1 + 2 lag / dt (exact for a reading held
    over several samples, a bound for a low-pass, whose mean keeps the white noise's variance).
    """
    lag_s = 0.0 if sensor_lag >= 1.0 else -dt_s / math.log1p(-sensor_lag)
    sigma = max(noise_rms_N, TRACK_NOISE_FLOOR_N)
    variance = sigma * sigma * (1.0 + 2.0 * lag_s / dt_s)
    drift = 0.5 * TOUCH_LIGHTEST_N
    p[P_TOUCH_DRIFT_N] = drift
    p[P_TOUCH_ALARM_N] = TOUCH_FALSE_ALARM * variance / (2.0 * drift)
    p[P_TOUCH_SKIP_S] = TOUCH_SKIP_S + TOUCH_SKIP_LAGS * lag_s


@njit(inline=True)
def reset_supervisor(p: np.ndarray, s: np.ndarray, y0: float) -> None:
    """Before any contact, the piston at rest at y0 [m]."""
    s[:] = 0.0
    s[S_Y_R] = y0
    s[S_Y_LAST] = y0
    s[S_K_SECANT] = p[P_K_START]
    s[S_T_LOST] = -1.0
    s[S_Y_FREE] = y0
    s[S_Y_PREV] = y0
    s[S_T_SOFTER] = math.inf


@njit(inline=True)
def start_tracker(p: np.ndarray, s: np.ndarray, f: float, y: float, k: float) -> None:
    """At a contact onset: the tracker starts from stiffness k [N/m], unknown (sd k)."""
    s[S_T_F], s[S_T_Y_LAG], s[S_T_Y] = f, y, y
    s[S_T_K], s[S_T_C] = k, 0.0
    s[S_T_P_KK], s[S_T_P_KC], s[S_T_P_CC] = k * k, 0.0, 100.0 * p[P_TRACK_NOISE]
    s[S_T_U] = 0.0


@njit(inline=True)
def track_stiffness(p: np.ndarray, s: np.ndarray, f: float, y: float) -> tuple[bool, bool]:
    """One sample of the stiffness tracker, in contact: force f [N], piston y [m].

    On a spring surface F = k (y - y_e), so per sample dF = k dy + c, c = -k dy_e the force
    change the piston did not make (a surface that moves; a stiffness that changes gives a
    pulse). A Kalman filter of (k, c), both random walks, on dF and dy low-passed alike at
    TRACK_CUTOFF_HZ (the position lagged first as the sensor lags the force): k is learned
    only from the piston's own motion (its speed off its mean by TRACK_MOTION_M_S), c takes
    what the surface does. A jump (TRACK_GATE, TRACK_JUMP_N) is put on c alone, the
    low-passes restart and k is unknown again. Returns (a jump, the piston still).
    It reads F and y only (never the law's estimates). About 50 flops and one division per
    sample.
    """
    a = p[P_TRACK_ALPHA]
    f_old, y_old = s[S_T_F], s[S_T_Y]
    s[S_T_F] += a * (f - f_old)
    s[S_T_Y_LAG] += p[P_SENSOR_LAG] * (y - s[S_T_Y_LAG])
    s[S_T_Y] += a * (s[S_T_Y_LAG] - y_old)
    z = s[S_T_F] - f_old
    u = s[S_T_Y] - y_old
    s[S_T_U] += p[P_TRACK_U_ALPHA] * (u - s[S_T_U])
    k, c = s[S_T_K], s[S_T_C]
    p_kk = s[S_T_P_KK] + p[P_TRACK_Q_K] * k * k
    p_kc = s[S_T_P_KC]
    p_cc = s[S_T_P_CC] + p[P_TRACK_Q_C]
    e = z - k * u - c
    still = abs(u - s[S_T_U]) < p[P_TRACK_U_MIN]
    if still:
        u = 0.0  # not the piston's own motion: the sample is taken as one of c alone
    h_k = p_kk * u + p_kc  # P h, h = (u, 1)
    h_c = p_kc * u + p_cc
    r = p[P_TRACK_NOISE]
    var = u * h_k + h_c + r
    if e * e > TRACK_GATE * TRACK_GATE * var and abs(f - f_old) > TRACK_JUMP_N:
        # A jump the piston did not make: the low-passes restart from this sample (their
        # tail would read as a force that follows the piston); c's variance grows by the
        # jump, and k is unknown again (a stiffness that jumps is such a jump).
        s[S_T_F], s[S_T_Y] = f, s[S_T_Y_LAG]
        s[S_T_P_KK], s[S_T_P_KC], s[S_T_P_CC] = max(p_kk, k * k), 0.0, p_cc + e * e
        return True, still
    inverse = 1.0 / var
    g_k, g_c = h_k * inverse, h_c * inverse
    s[S_T_K] = min(max(k + g_k * e, p[P_K_LOW]), p[P_K_HIGH])
    s[S_T_C] = c + g_c * e
    s[S_T_P_KK] = p_kk - g_k * h_k
    s[S_T_P_KC] = p_kc - g_k * h_c
    s[S_T_P_CC] = p_cc - g_c * h_c
    return False, False


@njit(inline=True)
def tracked_stiffness(s: np.ndarray) -> float:
    """The tracker's stiffness [N/m] once known within TRACK_SHARE, else -1."""
    k = s[S_T_K]
    return k if s[S_T_P_KK] < (TRACK_SHARE * k) ** 2 else -1.0


@njit(inline=True)
def raise_to_tracked(p: np.ndarray, s: np.ndarray) -> None:
    """Raise the secant to the tracked stiffness's lower bound when that is stiffer.

    A surface that stiffens slowly under a held force (a pad crossing from board onto
    aluminium over 2 s) changes the force by less than a re-measure's step: the secant stays
    at the soft surface's, the law's gain grows with k / k_s, and the loop rings from 2-3x
    (3000 -> 20000 N/m over 2 s at F_d 10: 3.6 / 2.9 N, linear / nonlinear; 1.1 / 1.3 N
    raised). The tracker learns k from the piston's own motion (the ringing is such motion),
    and a stiffer k_s only slows the loop: it may raise the secant, never lower it.
    """
    k_t = tracked_stiffness(s)
    if k_t > 0.0 and s[S_T_SOFTER] >= RAISE_HOLDOFF_S:
        low = k_t - TRACK_BOUND_SD * math.sqrt(s[S_T_P_KK])
        if low > RAISE_RATIO * s[S_K_SECANT]:
            s[S_K_SECANT] = min(low, p[P_K_HIGH])


@njit(inline=True)
def retreat_reading(k_new: float, k_s: float, f: float, f_d: float) -> float:
    """The secant re-measured over a retreat (force and piston both back) [N/m].

    Never softer while the force f is not RETREAT_UNDER_N under the setpoint f_d [N]:

    A surface that stiffens under a held force (1e4 -> 1e5 N/m over 2 s at F_d 25: the force
    rises at 110 N/s at the ramp's start) or one that approaches pushes the piston back, and
    the force falls by far less than the piston's retreat times the stiffness: the surface
    follows the piston up. The window read 3x softer (10876 -> 3625 N/m on 13600), the law's
    gain went 3.7x too high and the loop rang, 6.96 N off F_d (2.69 N with the rule). A
    surface that went softer is read as the piston goes deeper (`observe_contact`). A
    retreat that goes on with the force under the setpoint is not the loop's answer to the
    pressure, and the secant may be too stiff: a surface approaching at 5 mm/s on 1e5 N/m
    read 3x stiffer at its start (3e5 N/m); held there by this rule without its exception,
    the loop retreated with the force at 1.6 N, 38 N under F_d 40, for 2 s (nonlinear; main,
    without the rule: 7.85 N off F_d).
    """
    return max(k_new, k_s) if f > f_d - RETREAT_UNDER_N else k_new


@njit(inline=True)
def detect_touch(p: np.ndarray, s: np.ndarray, f: float) -> None:
    """Out of contact: does the pad still touch a surface, under the contact threshold?

    A one-sided CUSUM of the measured force f [N] against 0, S <- max(0, S + f - kappa),
    alarm at S > h (TOUCH_LIGHTEST_N, TOUCH_FALSE_ALARM), latched until the next contact: a
    surface that went 100x softer under the still pad is pressed with F_d / 100 (0.02-0.1 N,
    under 0.1 N of noise), one that comes back grazing the held pad with a few percent of F_d;
    both are there, and the hold after a loss (for a surface that left) only waited.
    """
    if s[S_T_LOST] < p[P_TOUCH_SKIP_S]:
        return
    s[S_TOUCH_SUM] = max(0.0, s[S_TOUCH_SUM] + f - p[P_TOUCH_DRIFT_N])
    if s[S_TOUCH_SUM] > p[P_TOUCH_ALARM_N]:
        s[S_TOUCHING] = 1.0


@njit(inline=True)
def restart_stale_window(
    p: np.ndarray, s: np.ndarray, f: float, y: float, was_set: bool, step: float
) -> None:
    """Age the secant's window; a re-measure's, older than SECANT_WINDOW_S, starts again here.

    Only once the secant is measured in this contact: the first window (0.5 N from the onset)
    may take long on a soft surface, and the onset's secant is only the approach's.
    """
    s[S_T_WINDOW] += p[P_DT]
    s[S_T_STIFFER] += p[P_DT]
    if was_set and s[S_T_WINDOW] > SECANT_WINDOW_S and abs(f - s[S_F_ONSET]) <= step:
        s[S_Y_ONSET], s[S_F_ONSET] = y, f
        s[S_T_WINDOW] = 0.0


@njit(inline=True)
def recession_stiffness(s: np.ndarray) -> float:
    """The stiffness [N/m] a force change is turned into a surface's motion with.

    The tracked one once known, else the secant. A surface that moves under the pad biases the
    secant (5 mm/s on 3e4 N/m read 1500 N/m while the tracker held 2.8e4): over it, 0.5 N read
    as a surface 0.3 mm away, a recession of 46 mm/s, and the search met the surface at 4.7 N.
    """
    k_t = tracked_stiffness(s)
    return k_t if k_t > 0.0 else s[S_K_SECANT]


@njit(inline=True)
def track_recession(p: np.ndarray, s: np.ndarray) -> None:
    """One contact sample of the surface's recession rate and the piston's speed [m/s].

    The surface is where the force would be nothing, y_e = y - F / k (`recession_stiffness`):
    its change over the last sample, and the piston's, low-passed at RECEDE_TIME_S. Read only
    at a loss (`faded_out`). It reads F and y only (never the law's estimates).
    """
    a, dt = p[P_RECEDE_ALPHA], p[P_DT]
    dy = s[S_Y_LAST] - s[S_Y_BEFORE]
    rate = (dy - (s[S_F_LAST] - s[S_F_BEFORE]) / recession_stiffness(s)) / dt
    s[S_V_RECEDE] += a * (rate - s[S_V_RECEDE])
    s[S_V_FOLLOW] += a * (dy / dt - s[S_V_FOLLOW])


@njit(inline=True)
def faded_out(p: np.ndarray, s: np.ndarray) -> bool:
    """At a loss that was neither a lift-off nor a throw: did the surface recede from the pad?

    Its recession rate above RECEDE_MIN_M_S and RECEDE_SD of its noise, with the piston going
    deeper: the pad followed a surface that left faster than the loop could (2 mm/s under
    F_d 2 N on 3e4 N/m), and the surface is still going. Held where the contact was lost it
    is never met again (10 s of search delay); searched for at once (`fade_search_speed`).
    """
    k = min(max(s[S_K_SECANT], p[P_K_LOW]), p[P_K_HIGH])
    floor = max(RECEDE_MIN_M_S, RECEDE_SD * p[P_RECEDE_NOISE] / k)
    return s[S_V_RECEDE] > floor and s[S_V_FOLLOW] > 0.0


@njit(inline=True)
def recession_across_loss(s: np.ndarray, f: float, y: float) -> float:
    """At a re-contact after a fade (force f [N], piston y [m]): the surface's rate [m/s].

    Where the surface was at the loss and is now (y - F / k at both), over the time between:
    a baseline of 50-100 ms and 0.1-0.2 mm, and the two forces near the threshold alike, so
    that a wrong secant nearly cancels (4.5e4 N/m on 3e4 read 1.2 mm/s in contact for 2 mm/s,
    and the law, started from it, lost the contact again within 40 ms). Never negative.
    """
    k, t = recession_stiffness(s), s[S_T_LOST]
    if t <= 0.0:
        return max(s[S_V_RECEDE], 0.0)
    moved = (y - f / k) - (s[S_Y_LAST] - s[S_F_LAST] / k)
    return max(moved / t, 0.0)


@njit(inline=True)
def resumed_surface_velocity(s: np.ndarray) -> float:
    """At a re-contact after a fade: the surface's measured recession rate [m/s], else 0.

    The law starts its surface velocity v_s from it (`_control_law`): from 0, its base moved
    by w_i e / k_s only (0.9 mm/s at 1 N of error, 3e4 N/m), under the 2 mm/s the surface
    went, and the contact faded again within 25 ms.
    """
    return s[S_V_RECEDE] if s[S_RESUMED] > 0.5 else 0.0


@njit(inline=True)
def observe_contact(p: np.ndarray, s: np.ndarray, f: float, y: float) -> bool:
    """Update the contact bookkeeping from the measured force f [N]; True at contact onset."""
    # Hysteresis: contact begins above the threshold and ends below half of it, so that the
    # sensor's noise at the threshold does not toggle it.
    threshold = 0.5 * p[P_CONTACT_N] if s[S_CONTACT] > 0.5 else p[P_CONTACT_N]
    contact = f > threshold
    onset = contact and s[S_CONTACT] < 0.5
    if onset:
        s[S_Y_ONSET], s[S_F_ONSET] = y, f
        s[S_T_WINDOW], s[S_T_STIFFER] = 0.0, STIFFER_JUMP_GAP_S
        s[S_RESUMED] = s[S_FADED]
        if s[S_FADED] > 0.5:
            # Back on the surface that receded from the pad: its secant to start from (the
            # default, 10x too soft at 3e4 N/m, made the loop ring 1 N deep and lose it
            # again), measured afresh after 0.5 N (a surface that went 100x softer over 50 ms
            # fades alike, and kept 100x too stiff the force never settled).
            s[S_V_RECEDE] = recession_across_loss(s, f, y)
        else:
            s[S_K_SECANT] = p[P_K_START]
        s[S_SECANT_SET] = 0.0
        if s[S_EVER] < 0.5 and y > s[S_Y_FREE]:
            # The first contact was pressed into from where no force was measured: the
            # secant over that approach (too stiff by the noise's share of f, the safe side).
            s[S_K_SECANT] = min(max(f / (y - s[S_Y_FREE]), p[P_K_LOW]), p[P_K_HIGH])
        if s[S_EVER] < 0.5 and p[P_LOAD_K] > 0.0 and s[S_K_SECANT] >= p[P_LOAD_K]:
            s[S_LOADING] = 1.0  # an impact: see supervise_valve
    elif not contact and s[S_EVER] < 0.5:
        if f <= 0.0:
            s[S_Y_FREE] = y
        s[S_F_MEAN] += p[P_TOUCH_ALPHA] * (f - s[S_F_MEAN])
    if contact:
        s[S_EVER] = 1.0
        if onset:
            s[S_Y_LAST], s[S_F_LAST] = y, f
        s[S_Y_BEFORE], s[S_F_BEFORE] = s[S_Y_LAST], s[S_F_LAST]
        s[S_Y_LAST], s[S_F_LAST] = y, f
        s[S_T_LOST] = 0.0
        # The secant over the last force change of at least `step`: the first after 0.5 N
        # (from the onset), later after 2 N. A change of force in the other sense than the
        # motion (the surface moved) restarts it without a new value.
        jump, still = False, False
        if onset:
            start_tracker(p, s, f, y, s[S_K_SECANT])
            if s[S_RESUMED] < 0.5:  # (on the same receding surface its rate goes on)
                s[S_V_RECEDE], s[S_V_FOLLOW] = 0.0, 0.0
            s[S_FADED] = 0.0
        else:
            jump, still = track_stiffness(p, s, f, y)
            track_recession(p, s)
        was_set = s[S_SECANT_SET] > 0.5  # measured before in this contact
        k_before = s[S_K_SECANT]
        step = 2.0 if was_set else 0.5
        restart_stale_window(p, s, f, y, was_set, step)
        dy = y - s[S_Y_ONSET]
        df = f - s[S_F_ONSET]
        k_s = s[S_K_SECANT]
        if jump and still and df < 0.0 and was_set:
            # The force fell at once, more than the piston's motion explains: a softer
            # surface, whichever way the noise moved the piston (a piston seen slightly back
            # read the 9 N fall of a x0.1 drop as 3x stiffer: 0.675 s to settle).
            s[S_K_SECANT] = max(min(k_s, p[P_K_START]), k_s / SECANT_RATIO, p[P_K_LOW])
            s[S_Y_ONSET], s[S_F_ONSET] = y, f
            s[S_T_WINDOW] = 0.0
        elif (
            jump
            and df > 0.0
            and was_set
            and (still or y <= s[S_Y_BEFORE])
            and s[S_T_STIFFER] >= STIFFER_JUMP_GAP_S
        ):
            # The force rose at once with the piston still: a stiffer surface (SECANT_WINDOW_S
            # leaves no long window from the hold before to read it from: a x10 stiffening
            # from 3000 N/m at F_d 4 N read nothing while the piston was pushed back, the law
            # retreated 2 mm on the soft secant and lost the contact: 0.585 s to settle).
            s[S_K_SECANT] = min(k_s * SECANT_RATIO, p[P_K_HIGH])
            s[S_Y_ONSET], s[S_F_ONSET] = y, f
            s[S_T_WINDOW], s[S_T_STIFFER] = 0.0, 0.0
        elif abs(df) > step:
            if df * dy > 0.0:
                k_new = df / dy
                if was_set:
                    # A re-measure moves it by at most SECANT_RATIO: a surface that moves
                    # under the pad changes the force with the piston nearly still, and one
                    # window read k_max (the law's gain 10x too low: a surface approaching
                    # at 2 mm/s held the force at the cap, 10 N over F_d).
                    k_new = min(max(k_new, k_s / SECANT_RATIO), SECANT_RATIO * k_s)
                    if dy < 0.0:
                        # A retreat from a force not under the setpoint (`retreat_reading`).
                        k_new = retreat_reading(k_new, k_s, f, s[S_F_D])
                s[S_SECANT_SET] = 1.0
            elif df < 0.0:
                # The surface went softer under the pad (or receded): at most the default, but
                # at most SECANT_RATIO softer than measured, and the next re-measure is
                # limited as well. A receding surface reads as softer: set to the default
                # (3000 N/m at 3e4) and measured afresh after 0.5 N, the law's gain went 10x
                # too high and the loop rang at ~40 Hz (2 mm/s: 1.44 N, 3.5 N nonlinear).
                k_new = max(min(k_s, p[P_K_START]), k_s / SECANT_RATIO)
            else:
                k_new = k_s  # the force rose with the piston back: the surface rose
            k_t = tracked_stiffness(s) if k_new < k_s and was_set else -1.0
            if k_t > 0.0:
                # Read softer, while the tracker knows the stiffness: no softer than it (a
                # surface receding at 5 mm/s read as softer 59 times in 2 s, the law's gain
                # up to 10x too high: a 17 Hz ringing, 3.9 N).
                k_new = max(k_new, min(k_t - TRACK_BOUND_SD * math.sqrt(s[S_T_P_KK]), k_s))
            s[S_K_SECANT] = min(max(k_new, p[P_K_LOW]), p[P_K_HIGH])
            s[S_Y_ONSET], s[S_F_ONSET] = y, f
            s[S_T_WINDOW] = 0.0
        if onset or s[S_K_SECANT] < k_before:
            s[S_T_SOFTER] = 0.0
        else:
            s[S_T_SOFTER] += p[P_DT]
        if was_set and not onset:
            raise_to_tracked(p, s)
    elif s[S_T_LOST] >= 0.0:
        if s[S_CONTACT] > 0.5:
            s[S_TOUCH_SUM], s[S_TOUCHING] = 0.0, 0.0  # the touch test counts from the loss
            df = s[S_F_BEFORE] - s[S_F_LAST]
            dy = s[S_Y_BEFORE] - s[S_Y_LAST]
            thrown = df > EXTRAPOLATE_N and dy > 0.0
            # Lifted off: from at least twice the threshold to under half of it in one
            # sample, the surface left the pad (a force that fades out is not a lift-off).
            lifted = not thrown and s[S_F_LAST] >= p[P_LIFT_OFF_N]
            s[S_LIFTED] = 1.0 if lifted else 0.0
            s[S_THROWN] = 1.0 if thrown else 0.0
            s[S_FADED] = 1.0 if not (thrown or lifted) and faded_out(p, s) else 0.0
            if thrown:
                # Thrown off a surface that jumped stiffer: the last position in contact was
                # deep in it; hold where the last two samples put the surface.
                zero = s[S_Y_LAST] - s[S_F_LAST] * dy / df
                zero += p[P_MARGIN] * dy / df  # pressed by the margin at the last two's stiffness
                s[S_Y_LAST] = min(s[S_Y_LAST], max(zero, p[P_Y_MIN]))
        detect_touch(p, s, f)
        s[S_T_LOST] += p[P_DT]
    s[S_CONTACT] = 1.0 if contact else 0.0
    return onset


@njit(inline=True)
def measured_impact_speed(p: np.ndarray, s: np.ndarray, f_set: float) -> float:
    """The search speed once the pad is found touching [m/s].

    The approach speed times sqrt(k_max / k_s), k_s the secant measured before the loss:
    moving at it into a surface as stiff as the one just left (a surface back grazing the
    held pad) peaks as an approach does on the stiffest of the range (half the margin, half
    a setpoint f_set [N] under it); a 1e5 N/m surface gone 100x softer is 1 mm from the
    contact threshold, 0.4 s at the approach speed, 0.23 s at this. Never slower than the
    approach speed nor faster than the free speed.
    """
    return impact_speed(p, s[S_K_SECANT], f_set)


@njit(inline=True)
def impact_speed(p: np.ndarray, k: float, f_set: float) -> float:
    """The approach speed times sqrt(k_max / k) [m/s] (`measured_impact_speed`).

    k [N/m] clamped to the stiffness range, the speed scaled for a setpoint f_set [N] under
    the margin, never slower than the approach speed nor faster than the free speed.
    """
    k = min(max(k, p[P_K_LOW]), p[P_K_HIGH])
    speed = p[P_APPROACH_SPEED] * math.sqrt(p[P_K_HIGH] / k) * min(1.0, f_set / p[P_MARGIN])
    return min(speed, max(p[P_FREE_SPEED], p[P_APPROACH_SPEED]))


@njit(inline=True)
def fade_search_speed(p: np.ndarray, s: np.ndarray, speed: float, f_set: float) -> float:
    """The search speed after a fading loss [m/s].

    The surface's last recession rate plus the speed a search meets a surface as stiff as the
    one just left with (`impact_speed`; at least `speed`, the approach speed out of contact):
    the pad closes on the receding surface as a search does on a still one, and meets it no
    harder. At most the free speed.
    """
    closing = max(speed, impact_speed(p, recession_stiffness(s), f_set))
    return max(closing, min(closing + s[S_V_RECEDE], p[P_FREE_SPEED]))


@njit(inline=True)
def supervise_reference(
    p: np.ndarray, s: np.ndarray, y_r: float, f: float, y: float, f_d: float, f_set: float
) -> float:
    """The law's reference y_r [m], limited (see the module docstring).

    f_d is the (shaped) setpoint the law follows, f_set the setpoint asked for, unshaped [N]:
    the approach speed is scaled for the impact to stay under the latter.
    """
    contact = s[S_CONTACT] > 0.5
    previous = s[S_Y_R]
    s[S_HOLDING] = 0.0
    s[S_F_D] = f_d
    if f_d >= f_set - LOAD_DONE_N or (not contact and s[S_T_LOST] > TOUCH_TIME_S):
        s[S_LOADING] = 0.0  # loaded, or lost (a bounce on the first impact is not a loss)
    if f_d <= p[P_CONTACT_N]:
        # Do not press: never deeper than before nor than the piston (so the reference holds
        # against any drift), and leave the surface if touching; before the first contact,
        # go down to the clearance above the expected surface, ready.
        top = min(previous, y - p[P_BACK_OFF] if contact else y)
        ready = p[P_EXPECTED] - p[P_CLEARANCE]
        if s[S_EVER] < 0.5 and not contact and previous < ready:
            top = min(previous + p[P_FREE_SPEED] * p[P_DT], max(y + p[P_LEAD], previous), ready)
        y_r = min(y_r, top)
    elif not contact:
        # Deepen at most at the approach speed, and stop while the piston lags by the lead
        # (never pull the reference back with a piston that bounces off).
        # The impact on the stiffest surface peaks at half the margin, and at half the
        # setpoint below it: a setpoint under the margin would be overshot by the impact.
        speed = p[P_APPROACH_SPEED]
        if s[S_EVER] > 0.5 or s[S_F_MEAN] <= p[P_TOUCH_N]:
            # ... until a first touch is over: then the pad rests on a soft surface
            speed *= min(1.0, f_set / p[P_MARGIN])
        if s[S_EVER] < 0.5 and previous < p[P_EXPECTED] - p[P_CLEARANCE]:
            speed = max(speed, p[P_FREE_SPEED])  # far above where the surface is expected
        if s[S_EVER] > 0.5:
            if previous > y + p[P_LEAD]:
                # The piston is far behind (thrown off a surface that jumped stiffer): start
                # again from it. Held ahead at the hold, the position loop drove a piston
                # thrown to the top stop back at 0.1-0.2 m/s, which the real cylinder cannot
                # brake: 3000 -> 3e5 N/m at F_d 20, re-contact at 113 N.
                previous = y
            if 0.0 <= s[S_T_LOST] < THROW_WINDOW_S and y < s[S_Y_LAST] - p[P_LEAD]:
                # The piston more than the lead above where the contact was lost, so soon
                # after the loss: that was a throw, whatever the last samples looked like (a
                # surface that leaves the pad does not push it up). A soft surface's spring
                # throws the pad off slowly (x10 at 1000 N/m, F_d 4 N, at once: 1.7 N in the
                # last sample, taken for a lift-off, held there and came back at the approach
                # speed from the top stop, 2.8 s to settle).
                s[S_THROWN], s[S_LIFTED], s[S_FADED] = 1.0, 0.0, 0.0
            if s[S_THROWN] > 0.5:
                # ... and come back as fast as the viscous friction alone could stop it
                # within the distance left to the hold (BRAKE_SHARE).
                left = s[S_Y_LAST] - previous
                speed = max(speed, min(p[P_FREE_SPEED], BRAKE_SHARE * p[P_BRAKE_RATE] * left))
        touching = s[S_EVER] > 0.5 and s[S_TOUCHING] > 0.5
        faded = s[S_EVER] > 0.5 and s[S_FADED] > 0.5
        if faded:
            speed = fade_search_speed(p, s, speed, f_set)
        if touching:
            speed = max(speed, measured_impact_speed(p, s, f_set))
        top = min(previous + speed * p[P_DT], max(y + p[P_LEAD], previous))
        if s[S_EVER] > 0.5:
            back = s[S_THROWN] > 0.5 and y >= s[S_Y_LAST]  # thrown, and back at the hold
            if s[S_T_LOST] < p[P_SEARCH_DELAY] and not (touching or back or faded):
                # Hold where the contact was lost, creeping only as deep as the stiffest
                # surface of the range can take within the impact margin; after a lift-off
                # not at all: the surface, back where it was, meets the piston wherever it
                # went, and the vented piston cannot be pulled back (see supervise_valve).
                # After a throw the surface did not leave, it pushed the pad off, and the
                # hold is only an extrapolation: once the piston is back at it the search
                # goes on at once (a ramp 1000 -> 1e5 N/m over 50 ms at F_d 25 N put the
                # hold 32 um above the surface, read from two samples of a stiffness still
                # rising: no contact for the 10 s delay). Until then the reference waits at
                # the hold: searching from where the law left it, deep in the surface, came
                # back 50 ms later (3e4 -> 3e5 N/m over 50 ms at F_d 25 N: 0.61 s to settle).
                if s[S_LIFTED] > 0.5:
                    top = min(top, s[S_Y_LAST])
                    s[S_HOLDING] = 1.0
                else:
                    top = min(top, s[S_Y_LAST] + p[P_HOLD_CREEP])
            else:
                top = min(top, s[S_Y_LAST] + p[P_SEARCH_EXTENSION])
                if back and s[S_T_LOST] < p[P_SEARCH_DELAY] and not touching:
                    # ... but within the hold's time no deeper than the setpoint and the
                    # margin need on the secant measured before the throw: a surface that
                    # pushed the pad off and then left, back where the hold put it, meets
                    # the piston as a search's impact would, not stroke-deep.
                    k = min(max(s[S_K_SECANT], p[P_K_LOW]), p[P_K_HIGH])
                    top = min(top, s[S_Y_LAST] + (f_set + p[P_MARGIN]) / k)
        y_r = min(y_r, top)
    else:
        # The reference deepens at most at the contact speed and retreats at most four times
        # as fast: a jump would make the stiff inner loop overshoot (off the surface when it
        # retreats), and a surface that stiffens within 50 ms needs a fast retreat.
        step = p[P_CONTACT_SPEED] * p[P_DT]
        y_r = min(max(y_r, previous - 4.0 * step), max(previous, y) + step)
    if s[S_CAPPED] > 0.5:
        # At the force cap the law's reference must not run ahead (it would wind up); while
        # loading an impact it goes back to the piston: a bounce on the approach left it 7 um
        # ahead, and it filled once the cap let go (linear, 3e5 N/m, F_d 2 N: 2.85 N).
        y_r = min(y_r, y if s[S_LOADING] > 0.5 else max(y, previous))
    y_r = min(max(y_r, p[P_Y_MIN]), p[P_Y_MAX])
    s[S_Y_R] = y_r
    return y_r


@njit(inline=True)
def supervise_valve(
    p: np.ndarray,
    s: np.ndarray,
    u: float,
    f_d: float,
    v_hat: float,
    f_p_hat: float,
    f: float,
    y: float,
) -> float:
    """The valve command u [V], bounded so that F_p' <= lambda (F_cap - F_p).

    F_p is the observer's pressure force (net of the load it holds), F_cap the smaller of the
    limit less a guard and the setpoint f_d [N] plus the impact margin: the cylinder never
    pushes much harder than asked. At rest F_p is the contact force, so the static force
    cannot pass the cap; a
    surface that jumps stiffer or rises into the tool pushes the piston back by itself, and
    the force falls to F_p within the contact's half period. (Bounding by the measured
    force instead would dump the chamber and throw the piston off the surface.)

    While holding after a lift-off (f [N] the measured force, y [m] the piston, y_h the
    hold): F_p' <= lambda_v (f + c max(y_h - y, 0) - F_p), lambda_v = 1 / dt, so that the
    pressure that pressed on the surface is vented within a sample instead of throwing the
    piston deeper (the second term lets a piston short of the hold back to it); and with the
    piston at or beyond the hold the valve does not fill: a fill can only push it deeper, and
    on the real cylinder the exhaust cannot pull it back (noise-driven fills crept it a
    further 10-17 um over a 2-10 s hold, 3-5 N at 3e5 N/m).

    On a cylinder whose valve flow is known, a piston measured going up faster than
    `P_THROW_SPEED` in contact or within THROW_WINDOW_S of it (pushed by a surface that jumped
    stiffer) gets the full exhaust (THROW_SHARE), whatever the law asks.

    While a first contact on a stiff surface loads (S_LOADING, module docstring) and the
    measured force is above f_d, F_cap is f_d itself: the impact is not filled on.

    A surface that stiffens under the pad (the measured force rising faster than
    STIFFENING_RATE_N_PER_S and above F_cap, or faster than FAST_STIFFENING_RATE_N_PER_S and
    above F_cap by the next sample at that rate; the piston pushed up; not a first impact that
    loads) is vented, F_p' <= lambda_v (0 - F_p), until the force, at its last rise, will be
    under F_cap by the next sample (on the real cylinder with the full exhaust, VENT_FULL_S):
    the least the cylinder can press is nothing, and the sooner it presses nothing the lower
    the peak (x10 over 50 ms at F_d 25 N from 3e4 N/m: 53.7 / 54.5 N, then 45.3 / 46.3 N; a
    free mass 38.2 N). Waiting for the force to be above F_cap cost a sample at 1 kHz: from
    10^4 N/m 56.0 / 57.4 N, now 54.1 / 54.2 N (linear / nonlinear, worst of 5 seeds; a free
    mass vented at once 49.5 N, a sample later 51.4 N: `situations.free_mass_peak_N`).
    """
    cap = min(p[P_F_CAP], f_d + p[P_MARGIN])
    if s[S_LOADING] > 0.5 and f > f_d:
        cap = min(cap, f_d)
    bound = (p[P_CHAMBER] * v_hat + p[P_LAMBDA] * (cap - f_p_hat)) / p[P_GAIN]
    rise = s[S_F_LAST] - s[S_F_BEFORE]  # the force's rise over the last sample [N]
    ahead = f + max(rise, 0.0)  # where it is by the next sample at that rate [N]
    fast = rise > FAST_STIFFENING_RATE_N_PER_S * p[P_DT]
    stiffening = v_hat < 0.0 and rise > STIFFENING_RATE_N_PER_S * p[P_DT] and s[S_LOADING] < 0.5
    if s[S_CONTACT] < 0.5:
        s[S_VENTING] = 0.0
    elif s[S_VENTING] < 0.5:
        if stiffening and (f > cap or (fast and ahead > cap)):
            s[S_VENTING] = 1.0
            # The full exhaust only for a vent that begins under the cap: a jump already
            # above it has had its peak, and emptying the chamber only slows the recovery.
            s[S_T_VENT] = 0.0 if f <= cap else VENT_FULL_S
    elif ahead <= cap:
        s[S_VENTING] = 0.0
    venting = s[S_VENTING] > 0.5
    early = s[S_T_VENT] + 0.5 * p[P_DT] < VENT_FULL_S  # the first VENT_FULL_S of it
    full = venting and p[P_VENT_FULL] > 0.5 and rise > 0.0 and early
    s[S_T_VENT] += p[P_DT]
    if venting:
        bound = min(bound, (p[P_CHAMBER] * v_hat - p[P_VENT_RATE] * f_p_hat) / p[P_GAIN])
    s[S_CAPPED] = 1.0 if u > bound else 0.0
    if s[S_HOLDING] > 0.5:
        if p[P_VENT_RATE] > 0.0:
            target = max(f, 0.0) + p[P_CHAMBER] * max(s[S_Y_R] - y, 0.0)
            vent = p[P_CHAMBER] * v_hat + p[P_VENT_RATE] * (target - f_p_hat)
            bound = min(bound, vent / p[P_GAIN])
        if y >= s[S_Y_R]:
            bound = min(bound, 0.0)
    up = s[S_Y_PREV] - y  # the piston's rise over the sample [m]
    s[S_Y_PREV] = y
    near = s[S_CONTACT] > 0.5 or 0.0 <= s[S_T_LOST] < THROW_WINDOW_S
    if p[P_THROW_SPEED] > 0.0 and near and up > p[P_THROW_SPEED] * p[P_DT]:
        return -math.inf  # thrown: full exhaust (the valve's command clips it to its range)
    if full:
        return -math.inf  # the real cylinder's exhaust: all of it (see the docstring)
    return min(u, bound)
