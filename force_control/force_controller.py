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
from scipy.linalg import expm

from force_control import _control_law as law
from force_control._adaptive_law import N_STATE as N_ADAPTIVE_STATE
from force_control._adaptive_law import S_K_HAT, build_adaptive_parameters, reset_adaptive
from force_control._impedance_law import N_STATE as N_IMPEDANCE_STATE
from force_control._impedance_law import build_impedance_parameters
from force_control._inner_loop import N_STATE as N_INNER_STATE
from force_control._inner_loop import build_inner_loop_parameters, reset_inner_loop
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
        )
        if supervisor[P_SUP_APPROACH] == 0.0:
            supervisor[P_SUP_APPROACH] = 1e3  # no limit: the law drives the approach
        # Observer of (y, y', F_p) with inputs (u, F_e): exact ZOH, poles placed in z.
        m, f, c, g = (
            model.mass_kg,
            model.damping_N_s_per_m,
            model.stiffness_N_per_m,
            model.force_rate_gain_N_per_V_s,
        )
        ao = np.array(
            [[0.0, 1.0, 0.0], [0.0, -f / m, 1.0 / m], [0.0, -c, -model.leak_rate_1_per_s]]
        )
        bo = np.array([[0.0, 0.0], [0.0, -1.0 / m], [g, 0.0]])
        block = np.zeros((5, 5))
        block[:3, :3] = ao
        block[:3, 3:] = bo
        e = expm(block * dt)
        ad, bd = e[:3, :3], e[:3, 3:]
        poles = np.exp(-loop.observer_pole_rad_s * dt * np.array([1.0, 1.1, 1.2]))
        try:
            gain = place_observer_poles(ad, poles)
        except ValueError as exc:
            raise ScenarioError(
                f"position_loop.observer_pole_rad_s = {loop.observer_pole_rad_s}: cannot place "
                f"the observer's poles at rate {self.rate_hz} Hz ({exc})"
            ) from exc
        inner = build_inner_loop_parameters(
            mass_kg=m,
            damping_N_s_per_m=f,
            stiffness_N_per_m=c,
            force_rate_gain_N_per_V_s=g,
            pole_rad_s=loop.pole_rad_s,
            design_stiffness_N_per_m=loop.design_stiffness_N_per_m,
            valve_limit_V=loop.valve_limit_V,
            observer_a=ad,
            observer_b=bd,
            observer_gain=gain,
            stroke_m=self.stroke_m,
            valve_flow=model.valve_flow,
        )
        vectors = (front, impedance, estimator, supervisor, inner)
        if not all(np.all(np.isfinite(v)) for v in vectors):
            raise ScenarioError("controller parameters are not finite (check the model and rate)")
        return vectors


def place_observer_poles(ad: FloatArray, poles: FloatArray) -> FloatArray:
    """Gain L (3) of the observer x' = Ad x + ... + L (y - x_1): eig(Ad - L e_1^T) = poles.

    Ackermann's formula on the dual pair (Ad^T, e_1), written for N = Ad - I and the poles
    less 1 (the same gain: shifting A and the poles by I changes neither side), with the
    observability matrix's columns scaled to unit norm: at a 1-10 kHz rate Ad is within
    1e-3 of the identity, and [b, Ad b, Ad^2 b] would be singular to working precision.
    (scipy.signal.place_poles gives the same gain, test; importing scipy.signal costs ~0.8 s
    of every run.)

    Raises:
        ValueError: The pair is not observable, or the placed poles are off.
    """
    n = ad.shape[0]
    shifted = ad.T - np.eye(n)
    b = np.zeros(n)
    b[0] = 1.0
    columns = [b]
    for _ in range(n - 1):
        columns.append(shifted @ columns[-1])
    w = np.column_stack(columns)
    scale = np.linalg.norm(w, axis=0)
    if np.any(scale == 0.0) or np.linalg.cond(w / scale) > 1e12:
        raise ValueError("the observer's output does not see every state (not observable)")
    phi = np.eye(n)
    for pole in poles:
        phi = phi @ (shifted - (pole - 1.0) * np.eye(n))
    # K = e_n^T W^-1 phi(N): solve with the scaled columns, then undo the scaling.
    row = np.linalg.solve((w / scale).T, np.eye(n)[:, -1]) / scale[-1]
    gain = row @ phi
    placed = np.sort(np.linalg.eigvals(ad - np.outer(gain, b)).real)
    if not np.allclose(placed, np.sort(poles), rtol=0.0, atol=1e-9):
        raise ValueError(f"placed poles {placed} differ from the requested {np.sort(poles)}")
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
