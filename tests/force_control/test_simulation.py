"""The simulation kernel runs exactly the controller object's step, reproducibly."""

from __future__ import annotations

import numpy as np
import pytest

from force_control import (
    ControllerConfig,
    Environment,
    ForceController,
    ForceSensorParams,
    Profile,
    ScenarioError,
    build_stated_model,
    simulate,
)


def test_kernel_equals_stepping_the_controller_object() -> None:
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1, seed=5))
    setpoint = Profile(times_s=np.array([0.0, 0.5]), values=np.array([10.0, 20.0]))
    environment = Environment(stiffness=Profile.constant(5000.0), position=Profile.constant(0.002))
    trace = simulate(config, setpoint, environment, 1.0)

    controller = ForceController(config)
    plant = build_stated_model()
    ad, bd = plant.discretize(config.dt_s, 5000.0)
    ad0, bd0 = plant.discretize(config.dt_s, 0.0)
    noise = 0.1 * np.random.default_rng(5).standard_normal(trace.t_s.size)
    x = np.zeros(3)
    for k, t in enumerate(trace.t_s):
        contact = x[0] > 0.002
        force = 5000.0 * (x[0] - 0.002) if contact else 0.0
        # Equal to rounding: the kernel sums the matrix products in another order.
        np.testing.assert_allclose(force, trace.f_contact_N[k], rtol=1e-9, atol=1e-12)
        u = controller.step(force + noise[k], x[0], 10.0 if t < 0.5 else 20.0)
        np.testing.assert_allclose(u, trace.u_valve_V[k], rtol=1e-9, atol=1e-12)
        x = (ad @ x + bd @ [u, 5000.0 * 0.002]) if contact else (ad0 @ x + bd0 @ [u, 0.0])
        if x[0] < 0.0:  # the end stop
            x[0], x[1] = 0.0, max(x[1], 0.0)


def test_same_seed_same_trace_other_seed_other_noise() -> None:
    def run(seed: int) -> np.ndarray:
        config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1, seed=seed))
        return simulate(config, Profile.constant(10.0), Environment(), 0.5).f_measured_N

    np.testing.assert_array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_bad_simulation_arguments() -> None:
    with pytest.raises(ScenarioError, match=r"duration_s = -1\.0: must be in \(0"):
        simulate(ControllerConfig(), Profile.constant(10.0), Environment(), -1.0)
    with pytest.raises(ScenarioError, match=r"initial_position_m = 0\.05: must be in \[0, 0\.03\]"):
        simulate(
            ControllerConfig(), Profile.constant(10.0), Environment(), 1.0, initial_position_m=0.05
        )
    with pytest.raises(ScenarioError, match=r"measurement not finite"):
        ForceController(ControllerConfig()).step(float("nan"), 0.0, 10.0)


def test_sensor_sample_rate_holds_readings() -> None:
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1, sample_rate_hz=250.0))
    trace = simulate(config, Profile.constant(10.0), Environment(), 1.0)
    measured = trace.f_measured_N
    # A new reading every 4th sample (1 kHz / 250 Hz), held in between.
    assert np.all(measured[1::4] == measured[0::4][: measured[1::4].size])
    assert np.any(measured[4::4] != measured[0:-4:4])
    with pytest.raises(ScenarioError, match=r"sensor\.sample_rate_hz = 300: must be"):
        simulate(
            ControllerConfig(sensor=ForceSensorParams(sample_rate_hz=300.0)),
            Profile.constant(10.0),
            Environment(),
            0.1,
        )


def test_position_noise_reaches_the_controller_not_the_piston() -> None:
    """The controller reads y + noise (the kernel equals stepping the object with it); the trace
    records the piston's true position, and the force noise of a seed is the same with it."""
    sensor = ForceSensorParams(noise_rms_N=0.1, seed=3, position_noise_rms_m=1e-6)
    config = ControllerConfig(sensor=sensor)
    environment = Environment(stiffness=Profile.constant(5000.0), position=Profile.constant(0.002))
    trace = simulate(config, Profile.constant(10.0), environment, 0.5)
    quiet = simulate(
        ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1, seed=3)),
        Profile.constant(10.0),
        environment,
        0.5,
    )
    np.testing.assert_array_equal(
        trace.f_measured_N - trace.f_contact_N, quiet.f_measured_N - quiet.f_contact_N
    )
    assert not np.allclose(trace.u_valve_V, quiet.u_valve_V)

    rng = np.random.default_rng(3)
    rng.standard_normal(trace.t_s.size)  # the force's noise is drawn first
    position_noise = 1e-6 * rng.standard_normal(trace.t_s.size)
    controller = ForceController(config)
    for k in range(trace.t_s.size):
        u = controller.step(trace.f_measured_N[k], trace.y_piston_m[k] + position_noise[k], 10.0)
        np.testing.assert_allclose(u, trace.u_valve_V[k], rtol=1e-9, atol=1e-12)
    # the recorded piston is the plant's, not the reading: the reading's second difference
    # would have an rms of sqrt(6) um
    assert np.std(np.diff(trace.y_piston_m, 2)) < 0.2 * np.sqrt(6.0) * 1e-6
