"""The position loop's observer: a steady-state Kalman filter of (y, y', F_p, F_e).

The gain is checked against the Kalman recursion run to convergence, and the inner loop it closes
(law frozen, y_r fixed) against a contact of any stiffness: the model has no contact stiffness
(F_e is a random walk), so stability for every k_e is a property of the design, not a given.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import _inner_loop as inner
from force_control.force_controller import ControllerConfig, design_kalman_gain
from force_control.force_sensor import ForceSensorParams

C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _kalman_by_recursion(ad: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    p = np.eye(4)
    for _ in range(200_000):
        gain = p @ C.T @ np.linalg.inv(C @ p @ C.T + r)
        nxt = ad @ (p - gain @ C @ p) @ ad.T + q
        if np.allclose(nxt, p, rtol=1e-12, atol=0.0):
            break
        p = nxt
    return p @ C.T @ np.linalg.inv(C @ p @ C.T + r)


@pytest.mark.parametrize("rate_hz", [200.0, 1000.0, 10000.0])
def test_gain_is_the_limit_of_the_kalman_recursion(rate_hz: float) -> None:
    config = ControllerConfig(rate_hz=rate_hz, setpoint_bandwidth_rad_s=0.0)
    ad, _, gain = config.build_observer()
    dt, loop = config.dt_s, config.position_loop
    q = np.diag(
        [
            0.0,
            0.0,
            loop.pressure_force_drift_N_per_sqrt_s**2 * dt,
            loop.contact_force_drift_N_per_sqrt_s**2 * dt,
        ]
    )
    r = np.diag([loop.position_noise_rms_m**2, 0.02**2])  # the noise floor: a sensor without
    np.testing.assert_allclose(gain, _kalman_by_recursion(ad, q, r), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(design_kalman_gain(ad, q, r), gain, rtol=1e-12)


def _inner_loop_in_contact(config: ControllerConfig, k_e: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed inner loop on the linear plant against a spring k_e: (A, B of the sensor noise)."""
    pl = config.build_parameters()[4]
    model, dt = config.model, config.dt_s
    m, f = model.mass_kg, model.damping_N_s_per_m
    k_a, k_v, k_p = pl[inner.P_K_A], pl[inner.P_K_V], pl[inner.P_K_P]
    a4 = pl[inner.P_AO : inner.P_AO + 16].reshape(4, 4)
    b4 = pl[inner.P_BO : inner.P_BO + 4]
    gain = pl[inner.P_KO : inner.P_KO + 8].reshape(4, 2)
    ad, bd = model.discretize(dt, k_e)
    z_x = np.zeros((2, 3))
    z_x[0, 0], z_x[1, 0] = 1.0, k_e  # measured (y, F) from the plant's state, plus noise on F
    correct = np.eye(4) - gain @ C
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


@pytest.mark.parametrize("rate_hz", [1000.0, 10000.0])
@pytest.mark.parametrize("k_e", [0.0, 500.0, 3.0e4, 3.0e5, 1.0e6, 1.0e7])
def test_the_inner_loop_is_stable_on_every_contact(rate_hz: float, k_e: float) -> None:
    config = ControllerConfig(rate_hz=rate_hz, setpoint_bandwidth_rad_s=0.0)
    a, _ = _inner_loop_in_contact(config, k_e)
    assert np.max(np.abs(np.linalg.eigvals(a))) < 0.9999


@pytest.mark.parametrize(("k_e", "share"), [(3.0e4, 0.1), (1.0e5, 0.27), (3.0e5, 0.55)])
def test_sensor_noise_reaches_the_contact_force_attenuated(k_e: float, share: float) -> None:
    """0.1 N of sensor noise: 8.2 / 22.5 / 46.3 % of it reaches the contact force at 3e4 / 1e5 /
    3e5 N/m (designed for 3 um of position noise; for 0.1 um 2.2 / 6.3 / 13.9 %). With the force
    as the observer's input it was 12 / 35 / 74 % (a gain of 2.5 at 10-20 Hz)."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    a, b = _inner_loop_in_contact(config, k_e)
    # the stationary covariance sum_k A^k B B^T A^kT by doubling (the states' scales, metres to
    # newtons, make scipy's direct Lyapunov solve ill-conditioned)
    covariance, power = np.outer(b, b) * 0.1**2, a
    for _ in range(40):
        covariance = covariance + power @ covariance @ power.T
        power = power @ power
    force_rms = k_e * np.sqrt(covariance[0, 0])
    assert force_rms < share * 0.1


def test_a_known_free_pad_takes_the_measured_force_without_moving_the_pressure_force() -> None:
    """Holding after a lift-off the contact force is the measured one: its fall from 10 N to 0
    moves the contact-force estimate to it and leaves the pressure force's alone; without the
    flag the same residual is partly read as a fall of the pressure force."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    pl = config.build_parameters()[4]
    estimates = []
    for free in (True, False):
        s = np.zeros(inner.N_STATE)
        s[inner.S_X1], s[inner.S_X3], s[inner.S_X4] = 0.002, 10.0, 10.0
        inner.observer_correct(pl, s, 0.002, 0.0, free)
        estimates.append((s[inner.S_X3], s[inner.S_X4]))
    (p_free, e_free), (p_bound, e_bound) = estimates
    assert e_free == 0.0 and p_free == 10.0
    assert e_bound > 1.0 and p_bound < 10.0 - 0.1
