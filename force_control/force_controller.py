"""The discrete-time force controllers: ordinary and adaptive impedance, one fixed-rate step.

`ForceController` packs its configuration into the kernels' parameter vectors once and steps
`_control_law.controller_step` on their state vectors: no allocation per step. The same step runs
inside the simulation kernel, so what is simulated is what a port to the machine would run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm, solve_discrete_are

from force_control import _control_law as law
from force_control._adaptive_law import N_STATE as N_ADAPTIVE_STATE
from force_control._adaptive_law import S_K_HAT, build_adaptive_parameters, reset_adaptive
from force_control._impedance_law import N_STATE as N_IMPEDANCE_STATE
from force_control._impedance_law import build_impedance_parameters
from force_control._inner_loop import N_STATE as N_INNER_STATE
from force_control._inner_loop import (
    P_AO,
    P_BO,
    P_K_A,
    P_K_P,
    P_K_V,
    P_KO,
    P_KO_QUIET,
    P_QUIET_FORCE,
    build_inner_loop_parameters,
    reset_inner_loop,
)
from force_control._supervisor import N_STATE as N_SUPERVISOR_STATE
from force_control._supervisor import P_APPROACH_SPEED as P_SUP_APPROACH
from force_control._supervisor import S_Y_R, build_supervisor_parameters, reset_supervisor
from force_control.adaptive_impedance import AdaptiveParams
from force_control.exceptions import ScenarioError
from force_control.force_sensor import ForceSensorParams
from force_control.impedance import ImpedanceParams
from force_control.pneumatic_plant import LinearPlant, build_stated_model
from force_control.position_loop import PositionLoopParams
from force_control.supervisor import SupervisorParams
from robot_description.schema import check_fields, param

__all__ = [
    "AdaptiveImpedanceController",
    "ControllerConfig",
    "ForceController",
    "ImpedanceController",
]

FloatArray = NDArray[np.float64]

LOOP_SHARE = 0.3
"""With Coulomb friction in the model, the force integral w_i is at most this share of the inner
loop's slow pole in contact, p^3 M / (3 p^2 M - k_0 + k_s): faster, it hunts against the friction
(a +-0.5 N, 6 Hz cycle at 1e5 N/m with 1 N of friction). 0.25 met 3 more situations on the
nonlinear cylinder, 0.3 kept the board/aluminium job closer (1.77 / 2.75 N against 2.8 / 5.4 N)."""
SENSOR_LAG_REFERENCE_S = 2.5e-3
"""A sensor that lags the force by tau (its low-pass filter, its sample-and-hold) scales the law's
force feedback (the integral w_i and the impedance filter's input) by 1 / (1 + tau / this): the
loop's least damped mode, at 35-60 rad/s, has a few degrees of phase to spare at 3e5 N/m
(zeta 0.31 without lag); a 20 Hz filter (8 ms) made it unstable (zeta -0.03), 200 Hz sampling
(2 ms) left zeta 0.16. Scaled, zeta >= 0.33 / 0.43 at 500-3e5 N/m (linearised loop)."""
FORCE_NOISE_FLOOR_N = 0.02
"""The observer's force noise is the sensor's stated noise, but at least this [N]: a sensor
stated noise-free would otherwise be believed sample by sample."""
FORCE_NOISE_CEILING_N = 0.3
"""... and at most this [N] (times the square root of the samples a reading is held): designed
for 0.4 / 0.5 / 1 N the inner loop is unstable from 7.4e5 / 5.8e5 / 4.3e5 N/m at 1 kHz (the
filter trusts the position so much that the stiff contact's mode is left undamped; review of
session 7); up to 0.3 N it is stable to 1e7 N/m."""
QUIET_SETPOINT_PER_NOISE = 50.0
"""The quiet observer (`_inner_loop`) runs while the setpoint is below this times the sensor's
stated noise (0.1 N: 5 N; a noise-free sensor: never)."""
QUIET_STIFFNESS_N_PER_M = 5.0e4
"""... on a contact whose measured secant is at least this stiff (linear plant): at 3e4 N/m 8 %
of the noise reaches the contact force with the other gain; the quiet one slows the 2 N holds'
loading there (3e4 N/m, k0 1e6: overshoot 4.6 -> 5.7 %)."""
QUIET_STIFFNESS_FRICTION_N_PER_M = 1.0e4
"""... or this stiff on a cylinder with Coulomb friction, where the other gain's correction of the
noise sets the friction hunting (nonlinear, 3 N holds: 4e4 N/m 7.0 -> 2.3 %, 5e4 N/m 5.4 ->
3.7 %; 3e4 N/m, 2 N: 4.3 -> 3.8 %), ..."""
STORM_TIME_CONSTANT_S = 0.02
"""... except in a storm: the force error (measured, filtered, minus the lagged setpoint),
low-passed with this time constant, ..."""
STORM_BAND_PER_NOISE = 5.0
"""... has left this times the sensor's noise ..."""
CALM_BAND_PER_NOISE = 2.0
"""... and has not yet been back within this times the noise ..."""
CALM_TIME_S = 0.1
"""... for this long."""
QUIET_DRIFT_PER_FORCE_NOISE_PER_SQRT_S = 10.0
"""The quiet observer's contact-force drift: this times the force noise it is designed for, per
sqrt(s) (1 N/sqrt(s) at 0.1 N, the default drift 3). 0.1 N of noise at 3e5 N/m: 23 % of it
reaches the contact force, 46 % with the default's gain (linearised inner loop); the 2 N holds'
overshoot 5.7-5.9 -> 2.9-3.1 % at 1e5 N/m, 11-18 -> 4.3-6.2 % at 3e5 N/m. Lower is unstable
(8: at 9e5 N/m, 1 kHz); at 10 N and above the slower estimate costs the stiff contact's damping
(overshoot 2-4 -> 6-9 % at 3e5 N/m behind a 20-30 Hz sensor filter): hence the setpoint's bound."""
OBSERVER_OUTPUT = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
"""C of the observer's measurements (y, F) on its state (y, y', F_p, F_e)."""
INNER_LOOP_CHECK_FACTOR = 3.0
"""The inner loop is checked stable on contacts up to this times the supervisor's largest
stiffness (`ControllerConfig.check_inner_loop`)."""
SETPOINT_JUMP_RATE_N_PER_S = 200.0
"""A setpoint that changes faster than this is a step and is shaped; slower, fed forward."""


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Everything the controller needs to know.

    Attributes:
        impedance: Target impedance and law.
        adaptive: Estimator settings; None for an ordinary impedance controller.
        position_loop: Inner loop tuning.
        sensor: Force sensor (its low-pass filter runs in the controller).
        model: The cylinder model the observer and the inner loop are designed on.
        rate_hz: Controller rate [Hz].
        supervisor: The safety supervisor around the law.
        force_limit_N: Safety limit: the supervisor keeps the measured force under it [N].
        stroke_m: Piston stroke; references are kept within [0, stroke] [m].
        setpoint_bandwidth_rad_s: Shape F_d through a critically damped second-order filter
            of this bandwidth before it drives the loop (0: the raw setpoint) [rad/s].
    """

    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)
    adaptive: AdaptiveParams | None = field(default_factory=AdaptiveParams)
    position_loop: PositionLoopParams = field(default_factory=PositionLoopParams)
    supervisor: SupervisorParams = field(default_factory=SupervisorParams)
    sensor: ForceSensorParams = field(default_factory=ForceSensorParams)
    model: LinearPlant = field(default_factory=build_stated_model)
    rate_hz: float = param(1000.0, "Hz", ge=1.0, le=1e6)
    force_limit_N: float = param(50.0, "N", gt=0.0, le=1e4)
    stroke_m: float = param(0.030, "m", gt=0.0, le=1.0)
    setpoint_bandwidth_rad_s: float = param(25.0, "rad/s", ge=0.0)

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)
        if self.setpoint_bandwidth_rad_s > 0.2 * self.rate_hz:
            raise ScenarioError(
                f"ControllerConfig.setpoint_bandwidth_rad_s = {self.setpoint_bandwidth_rad_s!r}: "
                f"must be in [0, {0.2 * self.rate_hz:g}] (0.2 rate_hz) [rad/s]"
            )
        loop, model = self.position_loop, self.model
        k_v_zero = 3.0 * loop.pole_rad_s**2 * model.mass_kg - model.stiffness_N_per_m
        if loop.design_stiffness_N_per_m > k_v_zero:
            raise ScenarioError(
                "ControllerConfig.position_loop.design_stiffness_N_per_m = "
                f"{loop.design_stiffness_N_per_m:g}: must be in [0, {k_v_zero:g}] (3 p^2 M - c: "
                "beyond, the velocity gain turns negative) [N/m]"
            )

    @property
    def dt_s(self) -> float:
        """Controller period [s]."""
        return 1.0 / self.rate_hz

    def build_observer(self, quiet: bool = False) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The observer of (y, y', F_p, F_e): exact-ZOH A (4x4), B (4) and Kalman gain (4x2).

        `quiet`: the quiet observer's gain (`_inner_loop`), whose contact-force drift is
        QUIET_DRIFT_PER_FORCE_NOISE_PER_SQRT_S times the force noise, if that is slower.

        Model: M y'' = F_p - f y' - F_e, F_p' = g U - c y' - leak F_p, F_e and the model's
        error on F_p random walks (the position loop's drift parameters); measured y (the
        sensor's stated position noise, at least the position loop's) and F (the sensor's
        noise within FORCE_NOISE_FLOOR_N and FORCE_NOISE_CEILING_N). The contact's stiffness
        is not in the model: F_e is whatever the measurements say it is.
        """
        model, dt, loop = self.model, self.dt_s, self.position_loop
        m, f, c, g = (
            model.mass_kg,
            model.damping_N_s_per_m,
            model.stiffness_N_per_m,
            model.force_rate_gain_N_per_V_s,
        )
        a = np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [0.0, -f / m, 1.0 / m, -1.0 / m],
                [0.0, -c, -model.leak_rate_1_per_s, 0.0],
                [0.0, 0.0, 0.0, 0.0],
            ]
        )
        block = np.zeros((5, 5))
        block[:4, :4] = a
        block[2, 4] = g
        e = expm(block * dt)
        ad, bd = e[:4, :4], e[:4, 4]
        hold = self.sensor.compute_hold(self.rate_hz)
        # A reading held over `hold` samples is used `hold` times: its variance counts as many.
        sigma_f = max(self.sensor.noise_rms_N, FORCE_NOISE_FLOOR_N) * math.sqrt(hold)
        sigma_f = min(sigma_f, FORCE_NOISE_CEILING_N)
        q_p = loop.pressure_force_drift_N_per_sqrt_s
        q_e = loop.contact_force_drift_N_per_sqrt_s
        if quiet:
            q_e = min(q_e, QUIET_DRIFT_PER_FORCE_NOISE_PER_SQRT_S * sigma_f)
        q = np.diag([0.0, 0.0, q_p**2 * dt, q_e**2 * dt])
        sigma_y = max(self.sensor.position_noise_rms_m, loop.position_noise_rms_m)
        r = np.diag([sigma_y**2, sigma_f**2])
        try:
            gain = design_kalman_gain(ad, q, r)
        except ValueError as exc:
            raise ScenarioError(
                "controller.position_loop: no stable observer for position_noise_rms_m = "
                f"{loop.position_noise_rms_m:g} m, pressure_force_drift_N_per_sqrt_s = {q_p:g}, "
                f"contact_force_drift_N_per_sqrt_s = {q_e:g} N/sqrt(s) at rate_hz = "
                f"{self.rate_hz:g} Hz ({exc}; the defaults are 3e-06 m, 30 and 3 N/sqrt(s))"
            ) from exc
        return ad, bd, gain

    def check_inner_loop(self, inner: FloatArray) -> None:
        """Refuse settings whose inner loop (law frozen) is unstable on some contact.

        The linearised loop (`inner_loop_in_contact`) is checked on 0 and 40 stiffnesses up to
        INNER_LOOP_CHECK_FACTOR times the supervisor's largest: the observer's model has no
        contact stiffness, so its stability on a stiff contact is not given by the design.
        (Necessary, not sufficient: the sensor's low-pass and sample-and-hold are not in it.)
        Where the quiet gain is unstable and the other is not, the quiet gain is switched off
        (`P_QUIET_FORCE` = 0): settings that were accepted without it stay accepted (a
        1e6 N/m range at 500 Hz was refused for the quiet gain, review of session 9).

        Raises:
            ScenarioError: Naming the stiffness where the loop is unstable and the settings.
        """
        top = INNER_LOOP_CHECK_FACTOR * self.supervisor.max_stiffness_N_per_m
        stiffnesses = np.concatenate([[0.0], np.geomspace(100.0, max(top, 200.0), 40)])

        def first_unstable(quiet: bool) -> tuple[float, float] | None:
            """(k_e, spectral radius) of the first unstable contact, None if all are stable."""
            for k_e in stiffnesses:
                a, _ = inner_loop_in_contact(self, inner, float(k_e), quiet)
                radius = float(np.max(np.abs(np.linalg.eigvals(a))))
                if radius >= 1.0:
                    return float(k_e), radius
            return None

        if inner[P_QUIET_FORCE] > 0.0 and first_unstable(quiet=True) is not None:
            inner[P_QUIET_FORCE] = 0.0  # never quiet
        unstable = first_unstable(quiet=False)
        if unstable is not None:
            k_e, radius = unstable
            loop = self.position_loop
            raise ScenarioError(
                f"controller.position_loop: the inner loop is unstable on a contact of "
                f"{k_e:.3g} N/m (in [0, {top:.3g}] N/m, {INNER_LOOP_CHECK_FACTOR:g} times "
                f"supervisor.max_stiffness_N_per_m; spectral radius {radius:.4f}) with "
                f"pole_rad_s = {loop.pole_rad_s:g} rad/s, position_noise_rms_m = "
                f"{loop.position_noise_rms_m:g} m, contact_force_drift_N_per_sqrt_s = "
                f"{loop.contact_force_drift_N_per_sqrt_s:g} N/sqrt(s) at rate_hz = "
                f"{self.rate_hz:g} Hz (a faster rate or a slower pole_rad_s)"
            )

    def build_parameters(self) -> tuple[FloatArray, ...]:
        """The kernels' parameter vectors: (front end, impedance, adaptive, supervisor, inner)."""
        dt = self.dt_s
        imp, loop, model, sup = self.impedance, self.position_loop, self.model, self.supervisor
        adaptive = self.adaptive
        contact_n = adaptive.contact_threshold_N if adaptive is not None else 1.0
        front = np.zeros(law.N_PARAMS)
        front[law.P_DT] = dt
        front[law.P_ALPHA] = self.sensor.compute_filter_coefficient(dt)
        # The supervisor holds the pressure force `guard_N` under the limit: so does the setpoint.
        front[law.P_F_MAX] = max(self.force_limit_N - sup.guard_N, 0.0)
        front[law.P_SHAPE_W] = self.setpoint_bandwidth_rad_s
        front[law.P_JUMP] = SETPOINT_JUMP_RATE_N_PER_S * dt
        front[law.P_ADAPTIVE] = 1.0 if adaptive is not None else 0.0
        lag = self.sensor.compute_lag_s(self.rate_hz)
        front[law.P_LAG] = -math.expm1(-dt / lag) if lag > 0.0 else 1.0
        impedance = build_impedance_parameters(
            dt_s=dt,
            law=imp.law,
            mass=imp.mass,
            damping=imp.damping,
            stiffness=imp.stiffness,
            target_position_m=imp.target_position_m,
        )
        a = adaptive if adaptive is not None else AdaptiveParams()
        estimator = build_adaptive_parameters(dt, a, imp)
        detune = 1.0 / (1.0 + lag / SENSOR_LAG_REFERENCE_S)
        estimator[law.ada.P_INTEGRAL_W] *= detune
        estimator[law.ada.P_K_REF] *= detune
        pole, mass = loop.pole_rad_s, model.mass_kg
        estimator[law.ada.P_LOOP_NUM] = pole**3 * mass
        estimator[law.ada.P_LOOP_DEN] = 3.0 * pole**2 * mass - loop.design_stiffness_N_per_m
        estimator[law.ada.P_LOOP_SHARE] = LOOP_SHARE if model.coulomb_friction_N > 0.0 else 0.0
        supervisor = build_supervisor_parameters(
            dt,
            sup,
            model,
            force_limit_N=self.force_limit_N,
            contact_threshold_N=contact_n,
            stroke_m=self.stroke_m,
            start_stiffness_N_per_m=imp.reference_stiffness_N_per_m,
            sensor_lag=front[law.P_LAG],
            force_noise_rms_N=self.sensor.noise_rms_N,
            setpoint_bandwidth_rad_s=self.setpoint_bandwidth_rad_s if adaptive is not None else 0.0,
            position_noise_rms_m=max(self.sensor.position_noise_rms_m, loop.position_noise_rms_m),
        )
        if supervisor[P_SUP_APPROACH] == 0.0:
            supervisor[P_SUP_APPROACH] = 1e3  # no limit: the law drives the approach
        ad, bd, gain = self.build_observer()
        noise = self.sensor.noise_rms_N
        quiet_force = QUIET_SETPOINT_PER_NOISE * noise
        friction = model.coulomb_friction_N > 0.0
        quiet_stiffness = QUIET_STIFFNESS_FRICTION_N_PER_M if friction else QUIET_STIFFNESS_N_PER_M
        quiet_gain = self.build_observer(quiet=True)[2] if quiet_force > 0.0 else gain
        inner = build_inner_loop_parameters(
            mass_kg=model.mass_kg,
            damping_N_s_per_m=model.damping_N_s_per_m,
            stiffness_N_per_m=model.stiffness_N_per_m,
            force_rate_gain_N_per_V_s=model.force_rate_gain_N_per_V_s,
            pole_rad_s=loop.pole_rad_s,
            design_stiffness_N_per_m=loop.design_stiffness_N_per_m,
            valve_limit_V=loop.valve_limit_V,
            observer_a=ad,
            observer_b=bd,
            observer_gain=gain,
            stroke_m=self.stroke_m,
            valve_flow=model.valve_flow,
            quiet_gain=quiet_gain,
            quiet_force_N=quiet_force,
            quiet_stiffness_N_per_m=quiet_stiffness,
            calm_alpha=-math.expm1(-dt / STORM_TIME_CONSTANT_S),
            storm_band_N=STORM_BAND_PER_NOISE * noise,
            calm_band_N=CALM_BAND_PER_NOISE * noise,
            calm_samples=round(CALM_TIME_S / dt),
            coulomb_friction_N=model.coulomb_friction_N,
            dt_s=dt,
        )
        vectors = (front, impedance, estimator, supervisor, inner)
        if not all(np.all(np.isfinite(v)) for v in vectors):
            raise ScenarioError("controller parameters are not finite (check the model and rate)")
        self.check_inner_loop(inner)
        return vectors


def inner_loop_in_contact(
    config: ControllerConfig, inner: FloatArray, k_e: float, quiet: bool = False
) -> tuple[FloatArray, FloatArray]:
    """The inner loop (law frozen, y_r = 0) against a spring k_e [N/m], linearised, per sample.

    State (plant y, y', F_p; the observer's prediction, 4); returns (A, B), B the input of the
    force sensor's noise [N]. The sample as `_control_law` runs it: correct with (y, F),
    command from the corrected estimate, predict with that command (no valve compensation,
    no end stops, no sensor low-pass or hold); `quiet`: with the quiet observer's gain.
    """
    model, dt = config.model, config.dt_s
    m, f = model.mass_kg, model.damping_N_s_per_m
    k_a, k_v, k_p = inner[P_K_A], inner[P_K_V], inner[P_K_P]
    a4 = inner[P_AO : P_AO + 16].reshape(4, 4)
    b4 = inner[P_BO : P_BO + 4]
    start = P_KO_QUIET if quiet else P_KO
    gain = inner[start : start + 8].reshape(4, 2)
    c = OBSERVER_OUTPUT
    ad, bd = model.discretize(dt, k_e)
    z_x = np.zeros((2, 3))
    z_x[0, 0], z_x[1, 0] = 1.0, k_e  # measured (y, F) from the plant's state, noise on F
    correct = np.eye(4) - gain @ c
    k_hat = np.array([0.0, -k_v + k_a * f / m, -k_a / m, k_a / m])  # u on the estimate
    u_x = -k_p * np.array([1.0, 0.0, 0.0]) + k_hat @ gain @ z_x
    u_prior, u_noise = k_hat @ correct, k_hat @ gain[:, 1]
    a = np.zeros((7, 7))
    b = np.zeros(7)
    a[:3, :3] = ad + np.outer(bd[:, 0], u_x)
    a[:3, 3:] = np.outer(bd[:, 0], u_prior)
    b[:3] = bd[:, 0] * u_noise
    a[3:, :3] = a4 @ gain @ z_x + np.outer(b4, u_x)
    a[3:, 3:] = a4 @ correct + np.outer(b4, u_prior)
    b[3:] = a4 @ gain[:, 1] + b4 * u_noise
    return a, b


def design_kalman_gain(ad: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
    """The steady-state Kalman gain K (4x2) of the filtered form x = x_pred + K (z - C x_pred).

    `ad` is the observer's transition over a sample, `q` the process noise covariance per
    sample, `r` the measurement noise covariance of z = (y, F_e).

    Raises:
        ValueError: No stabilising solution (the model is not observable from y and F).
    """
    c = OBSERVER_OUTPUT
    try:
        p = solve_discrete_are(ad.T, c.T, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"no steady-state Kalman gain ({exc})") from exc
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    closed = ad - ad @ gain @ c
    if not np.all(np.isfinite(gain)) or np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        raise ValueError("the Kalman gain does not give a stable observer")
    return gain


class ForceController:
    """A force controller stepped at a fixed rate.

    Args:
        config: The controller's configuration.
    """

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self.parameters = config.build_parameters()
        self.state = (
            np.zeros(law.N_STATE),
            np.zeros(N_IMPEDANCE_STATE),
            np.zeros(N_ADAPTIVE_STATE),
            np.zeros(N_SUPERVISOR_STATE),
            np.zeros(N_INNER_STATE),
        )
        self.reset()

    def reset(self, piston_position_m: float = 0.0) -> None:
        """Back to the initial estimates, the piston at rest at `piston_position_m` [m]."""
        adaptive = self.config.adaptive or AdaptiveParams()
        front, impedance, estimator, supervisor, inner = self.state
        law.reset_front(self.parameters[0], front)
        impedance[:] = 0.0
        reset_adaptive(estimator, adaptive.initial_stiffness_N_per_m, adaptive.initial_position_m)
        reset_supervisor(self.parameters[3], supervisor, piston_position_m)
        reset_inner_loop(inner, piston_position_m)

    def step(
        self, measured_force_N: float, piston_position_m: float, desired_force_N: float
    ) -> float:
        """One sample: returns the valve command [V].

        Args:
            measured_force_N: Force sensor reading [N].
            piston_position_m: Piston displacement along the tool axis [m].
            desired_force_N: Force setpoint [N] (clipped to [0, force_limit_N]).
        """
        if not (math.isfinite(measured_force_N) and math.isfinite(piston_position_m)):
            raise ScenarioError(
                f"measurement not finite: force {measured_force_N} N, "
                f"position {piston_position_m} m"
            )
        return float(
            law.controller_step(
                self.parameters,
                self.state,
                float(measured_force_N),
                float(piston_position_m),
                float(desired_force_N),
            )
        )

    @property
    def stiffness_estimate_N_per_m(self) -> float:
        """k_e_hat [N/m]."""
        return float(self.state[2][S_K_HAT])

    @property
    def position_estimate_m(self) -> float:
        """y_e_hat [m]."""
        return float(law.ada.surface_estimate(self.state[2]))

    @property
    def reference_position_m(self) -> float:
        """The piston reference y_r of the last step [m]."""
        return float(self.state[3][S_Y_R])


class ImpedanceController(ForceController):
    """Ordinary position-based impedance control (paper §3.1–3.3), fixed target y_d."""

    def __init__(self, config: ControllerConfig) -> None:
        if config.adaptive is not None:
            raise ScenarioError("an ImpedanceController has no estimator: set adaptive = None")
        super().__init__(config)


class AdaptiveImpedanceController(ForceController):
    """Indirect adaptive impedance control (paper §3.4): y_d from online k_e, y_e estimates."""

    def __init__(self, config: ControllerConfig) -> None:
        if config.adaptive is None:
            raise ScenarioError("an AdaptiveImpedanceController needs adaptive parameters")
        if config.impedance.law != "force_error":
            raise ScenarioError(
                f"impedance.law = {config.impedance.law!r}: the adaptive controller's Eq. 25 "
                "belongs to the 'force_error' law"
            )
        super().__init__(config)
