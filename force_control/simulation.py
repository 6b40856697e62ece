"""Fixed-rate closed-loop simulation: controller + pneumatic cylinder + environment.

The controller runs at its rate; between samples the linear plant is integrated exactly (zero
order hold on the valve command and on k_e y_e; `LinearPlant.discretize`). Contact is decided
at each sample: a contact that starts or ends inside a sample is seen at the next one (at
1 kHz and piston speeds of mm/s, a few µm). The piston stops at the ends of its stroke.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from force_control import _control_law as law
from force_control._validation import check_number
from force_control.environment import Environment
from force_control.exceptions import ScenarioError
from force_control.force_controller import ControllerConfig, ForceController
from force_control.nonlinear_plant import NonlinearPlantParams, run_nonlinear_loop
from force_control.pneumatic_plant import LinearPlant, build_stated_model
from force_control.profile import Profile

__all__ = ["NONLINEAR_SUBSTEPS", "ForceTrace", "simulate", "simulate_signals"]

NONLINEAR_SUBSTEPS = 20
"""RK4 steps of the nonlinear plant per controller sample (converged: see the tests)."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class ForceTrace:
    """One simulated run, one entry per controller sample (the columns of force.csv)."""

    t_s: FloatArray
    f_desired_N: FloatArray
    f_contact_N: FloatArray
    f_measured_N: FloatArray
    y_piston_m: FloatArray
    u_valve_V: FloatArray
    k_e_true_N_per_m: FloatArray
    k_e_hat_N_per_m: FloatArray
    y_e_true_m: FloatArray
    y_e_hat_m: FloatArray
    y_reference_m: FloatArray
    estimator_origin_m: FloatArray
    f_shaped_N: FloatArray
    runtime_s: float

    @property
    def force_error_N(self) -> FloatArray:
        """F_contact - F_desired [N]."""
        return self.f_contact_N - self.f_desired_N


def simulate(
    config: ControllerConfig,
    setpoint: Profile,
    environment: Environment,
    duration_s: float,
    *,
    plant: LinearPlant | NonlinearPlantParams | None = None,
    initial_position_m: float = 0.0,
) -> ForceTrace:
    """Run the closed loop for `duration_s` at the controller's rate.

    Args:
        config: The controller (its sensor settings give the measurement noise).
        setpoint: F_d(t) [N].
        environment: k_e(t) [N/m], y_e(t) [m].
        duration_s: Length of the run [s].
        plant: The cylinder that is simulated: a linear plant (exact ZOH), or the nonlinear
            model (RK4, 20 steps per sample); default: the stated model (§2.5).
        initial_position_m: Piston position at t = 0, at rest [m].

    Returns:
        The trace, one row per controller sample.
    """
    duration = check_number("duration_s", duration_s, 0.0, 1e6, "s", low_open=True)
    n = round(duration / config.dt_s)
    t = np.arange(n) * config.dt_s
    return simulate_signals(
        config,
        setpoint.sample(t),
        environment.stiffness.sample(t),
        environment.position.sample(t),
        plant=plant,
        initial_position_m=initial_position_m,
    )


def simulate_signals(
    config: ControllerConfig,
    desired_force_N: FloatArray,
    stiffness_N_per_m: FloatArray,
    surface_position_m: FloatArray,
    *,
    disturbance_N: FloatArray | None = None,
    plant: LinearPlant | NonlinearPlantParams | None = None,
    initial_position_m: float = 0.0,
) -> ForceTrace:
    """Run the closed loop on signals given per controller sample (e.g. along a trajectory).

    Args:
        config: The controller.
        desired_force_N: F_d at each sample [N].
        stiffness_N_per_m: k_e at each sample [N/m].
        surface_position_m: y_e at each sample, along the piston's axis [m].
        disturbance_N: Extra force on the piston along the tool axis [N].
        plant: The simulated cylinder (see `simulate`).
        initial_position_m: Piston position at t = 0, at rest [m].
    """
    check_number("initial_position_m", initial_position_m, 0.0, config.stroke_m, "m")
    plant = build_stated_model() if plant is None else plant
    dt = config.dt_s
    f_d = np.ascontiguousarray(desired_force_N, dtype=float)
    k_e = np.ascontiguousarray(stiffness_N_per_m, dtype=float)
    y_e = np.ascontiguousarray(surface_position_m, dtype=float)
    n = f_d.size
    if k_e.shape != (n,) or y_e.shape != (n,):
        raise ScenarioError(
            f"signals differ in length: F_d {f_d.shape}, k_e {k_e.shape}, y_e {y_e.shape}"
        )
    if not (np.all(np.isfinite(f_d)) and np.all(np.isfinite(y_e)) and np.all(k_e > 0.0)):
        raise ScenarioError("signals must be finite, with k_e > 0 [N/m]")
    d = np.zeros(n) if disturbance_N is None else np.ascontiguousarray(disturbance_N, dtype=float)
    t: FloatArray = np.arange(n) * dt  # type: ignore[assignment]  # numpy stubs: floating[Any]
    rng = np.random.default_rng(config.sensor.seed)
    noise = np.empty((n, 2))  # on the force [N], on the position [m]
    noise[:, 0] = config.sensor.noise_rms_N * rng.standard_normal(n)
    noise[:, 1] = config.sensor.position_noise_rms_m * rng.standard_normal(n)
    hold = config.sensor.compute_hold(config.rate_hz)
    controller = ForceController(config)
    controller.reset(initial_position_m)
    out = np.empty((n, law.N_OUT))
    if isinstance(plant, NonlinearPlantParams):
        x0 = np.array([initial_position_m, 0.0, plant.operating_pressure_Pa(0.0)])
        start = time.perf_counter()
        run_nonlinear_loop(
            plant.build_vector(),
            controller.parameters,
            controller.state,
            k_e,
            y_e,
            f_d,
            noise,
            hold,
            d,
            x0,
            dt,
            NONLINEAR_SUBSTEPS,
            out,
        )
    else:
        values, mode = np.unique(k_e, return_inverse=True)
        ad = np.empty((values.size + 1, 3, 3))
        bd = np.empty((values.size + 1, 3, 2))
        ad[0], bd[0] = plant.discretize(dt, 0.0)
        for i, value in enumerate(values):
            ad[i + 1], bd[i + 1] = plant.discretize(dt, float(value))
        start = time.perf_counter()
        law.run_linear_loop(
            controller.parameters,
            controller.state,
            ad,
            bd,
            (mode + 1).astype(np.int64),
            k_e,
            y_e,
            f_d,
            noise,
            hold,
            d,
            np.array([initial_position_m, 0.0, 0.0]),
            config.stroke_m,
            out,
        )
    runtime = time.perf_counter() - start
    return ForceTrace(
        t_s=t,
        f_desired_N=np.minimum(np.maximum(f_d, 0.0), config.force_limit_N),
        f_contact_N=out[:, law.OUT_F_TRUE],
        f_measured_N=out[:, law.OUT_F_MEAS],
        y_piston_m=out[:, law.OUT_Y],
        u_valve_V=out[:, law.OUT_U],
        k_e_true_N_per_m=k_e,
        k_e_hat_N_per_m=out[:, law.OUT_K_HAT],
        y_e_true_m=y_e,
        y_e_hat_m=out[:, law.OUT_Y_HAT],
        y_reference_m=out[:, law.OUT_Y_R],
        estimator_origin_m=out[:, law.OUT_Y_0],
        f_shaped_N=out[:, law.OUT_F_S],
        runtime_s=runtime,
    )
