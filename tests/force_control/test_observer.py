"""The position loop's observer: a steady-state Kalman filter of (y, y', F_p, F_e).

The gain is checked against the Kalman recursion run to convergence, and the inner loop it closes
(law frozen, y_r fixed) against a contact of any stiffness: the model has no contact stiffness
(F_e is a random walk), so stability for every k_e is a property of the design, not a given.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from force_control import _inner_loop as inner
from force_control.exceptions import ScenarioError
from force_control.force_controller import (
    OBSERVER_OUTPUT,
    ControllerConfig,
    design_kalman_gain,
    inner_loop_in_contact,
)
from force_control.force_sensor import ForceSensorParams
from force_control.position_loop import PositionLoopParams
from force_control.supervisor import SupervisorParams

C = OBSERVER_OUTPUT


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
    return inner_loop_in_contact(config, config.build_parameters()[4], k_e)


@pytest.mark.parametrize("quiet", [False, True])
@pytest.mark.parametrize("k_e", [0.0, 3.0e4, 3.0e5])
def test_the_linearisation_is_what_the_kernels_do(k_e: float, quiet: bool) -> None:
    """The kernels' correct / command / predict on the linear plant against a spring, from a
    perturbed state, follow the linearised loop's A to rounding (y_r and the surface 10 mm
    down, so that the end stops stay out of it), with either observer gain."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    pl = config.build_parameters()[4]
    a, _ = inner_loop_in_contact(config, pl, k_e, quiet)
    ad, bd = config.model.discretize(config.dt_s, k_e)
    y0 = 0.01
    x = np.array([y0 + 2e-5, 1e-3, 0.5])  # plant: y, y', F_p
    s = np.zeros(inner.N_STATE)
    s[inner.S_X1] = y0
    z = np.concatenate([[2e-5, 1e-3, 0.5], np.zeros(4)])  # the same, as deviations
    for _ in range(300):
        f = k_e * (x[0] - y0)
        inner.observer_correct(pl, s, x[0], f, False, quiet)
        u = inner.inner_loop_command(pl, s, y0, x[0])
        inner.observer_predict(pl, s, u, x[0], f)
        x = ad @ x + bd @ np.array([u, k_e * y0])
        z = a @ z
        deviation = np.array([x[0] - y0, x[1], x[2], s[0] - y0, s[1], s[2], s[3]])
        np.testing.assert_allclose(deviation, z, rtol=1e-6, atol=1e-9 * (1.0 + abs(z).max()))


@pytest.mark.parametrize("quiet", [False, True])
@pytest.mark.parametrize("rate_hz", [1000.0, 10000.0])
@pytest.mark.parametrize("noise_N", [0.0, 0.1, 0.3, 1.0, 5.0])
def test_the_inner_loop_is_stable_on_every_contact(
    rate_hz: float, noise_N: float, quiet: bool
) -> None:
    """On 0 and 200 stiffnesses up to 1e7 N/m, with either observer gain. A sensor noisier than
    0.3 N is designed for as 0.3 N: designed for 1 N the loop was unstable from 4.3e5 N/m
    (review of session 7)."""
    config = ControllerConfig(
        rate_hz=rate_hz,
        setpoint_bandwidth_rad_s=0.0,
        sensor=ForceSensorParams(noise_rms_N=noise_N),
    )
    pl = config.build_parameters()[4]
    for k_e in np.concatenate([[0.0], np.geomspace(100.0, 1e7, 200)]):
        a, _ = inner_loop_in_contact(config, pl, k_e, quiet)
        assert np.max(np.abs(np.linalg.eigvals(a))) < 0.9999, k_e


def test_settings_whose_inner_loop_is_unstable_are_refused() -> None:
    """A 200 Hz controller with the 200 rad/s poles is unstable even in free motion."""
    with pytest.raises(ScenarioError, match=r"controller\.position_loop: the inner loop is "):
        ControllerConfig(rate_hz=200.0, setpoint_bandwidth_rad_s=0.0).build_parameters()
    with pytest.raises(ScenarioError, match=r"contact_force_drift_N_per_sqrt_s = 0\.1"):
        ControllerConfig(
            position_loop=PositionLoopParams(contact_force_drift_N_per_sqrt_s=0.1)
        ).build_parameters()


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


def _noise_share(config: ControllerConfig, k_e: float, quiet: bool) -> float:
    """The share of the force sensor's noise that reaches the contact force (linearised)."""
    a, b = inner_loop_in_contact(config, config.build_parameters()[4], k_e, quiet)
    covariance, power = np.outer(b, b), a
    for _ in range(40):
        covariance = covariance + power @ covariance @ power.T
        power = power @ power
    return float(k_e * np.sqrt(covariance[0, 0]))


@pytest.mark.parametrize(("k_e", "share"), [(3.0e4, 0.05), (1.0e5, 0.12), (3.0e5, 0.25)])
def test_the_quiet_observer_passes_about_half_the_noise(k_e: float, share: float) -> None:
    """Designed for a contact-force drift of 10 times the 0.1 N noise (1 N/sqrt(s), not 3): 4.3 /
    11.1 / 22.7 % of the sensor's noise reaches the contact force at 3e4 / 1e5 / 3e5 N/m (8.2 /
    22.5 / 46.3 % with the other gain)."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    quiet = _noise_share(config, k_e, True)
    assert quiet < share
    assert quiet < 0.55 * _noise_share(config, k_e, False)


@pytest.mark.parametrize(
    ("noise_N", "f_d", "contact", "k_s", "quiet"),
    [
        (0.1, 2.0, True, 3.0e5, True),
        (0.1, 4.9, True, 5.0e4, True),
        (0.1, 5.0, True, 3.0e5, False),  # 50 times the noise
        (0.1, 2.0, True, 3.0e4, False),  # a soft contact
        (0.1, 2.0, False, 3.0e5, False),  # no contact
        (0.0, 0.5, True, 3.0e5, False),  # a noise-free sensor
    ],
)
def test_the_quiet_gain_corrects_at_low_setpoints_on_stiff_contacts(
    noise_N: float, f_d: float, contact: bool, k_s: float, quiet: bool
) -> None:
    """The quiet gain below 50 times the sensor's stated noise (5 N at 0.1 N) in a contact
    measured at least 5e4 N/m stiff, the other gain otherwise; it corrects a 1 N force residual
    into the estimates by its own gain, and (noise 0.1 N) by much less into the contact force."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=noise_N))
    pl = config.build_parameters()[4]
    assert inner.is_quiet(pl, np.zeros(inner.N_STATE), f_d, contact, k_s) == quiet
    for used in (False, True):
        start = inner.P_KO_QUIET if used else inner.P_KO
        s = np.zeros(inner.N_STATE)
        s[inner.S_X1] = 0.002
        inner.observer_correct(pl, s, 0.002, 1.0, False, used)
        np.testing.assert_allclose(s[inner.S_X2 : inner.S_X4 + 1], pl[start + 3 : start + 8 : 2])
    if noise_N > 0.0:  # it trusts the force less
        quiet_gain = pl[inner.P_KO_QUIET : inner.P_KO_QUIET + 8].reshape(4, 2)
        assert quiet_gain[3, 1] < 0.6 * config.build_observer()[2][3, 1]


def test_a_quiet_gain_unstable_in_the_range_is_switched_off_not_refused() -> None:
    """A 1e6 N/m range at 500 Hz: the default gain is stable, the quiet one is not (it was
    refused, review of session 9); the controller builds, never quiet."""
    config = ControllerConfig(
        rate_hz=500.0,
        sensor=ForceSensorParams(noise_rms_N=0.1),
        supervisor=SupervisorParams(max_stiffness_N_per_m=1.0e6),
    )
    pl = config.build_parameters()[4]
    assert pl[inner.P_QUIET_FORCE] == 0.0
    assert not inner.is_quiet(pl, np.zeros(inner.N_STATE), 1.0, True, 1.0e6)
    # ... and the quiet gain is unstable there indeed.
    radius = [
        float(np.max(np.abs(np.linalg.eigvals(inner_loop_in_contact(config, pl, k, True)[0]))))
        for k in np.geomspace(100.0, 3.0e6, 40)
    ]
    assert max(radius) >= 1.0
    # At 1 kHz it is kept.
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    assert config.build_parameters()[4][inner.P_QUIET_FORCE] == pytest.approx(5.0)


def test_with_coulomb_friction_the_quiet_gain_runs_from_softer_contacts() -> None:
    """On a cylinder with Coulomb friction the default gain's correction of the noise sets the
    friction hunting (nonlinear, 4e4 N/m at 3 N: one seed of five at 6.8 %): the quiet gain
    runs from 1e4 N/m there, from 5e4 N/m without friction."""
    noisy = ForceSensorParams(noise_rms_N=0.1)
    plain = ControllerConfig(sensor=noisy).build_parameters()[4]
    model = replace(ControllerConfig().model, coulomb_friction_N=1.0)
    rough = ControllerConfig(sensor=noisy, model=model).build_parameters()[4]
    s = np.zeros(inner.N_STATE)
    cases = [(5.0e3, False, False), (2.0e4, False, True), (5.0e4, True, True)]
    for k_s, in_plain, in_rough in cases:
        assert inner.is_quiet(plain, s, 2.0, True, k_s) == in_plain
        assert inner.is_quiet(rough, s, 2.0, True, k_s) == in_rough


def test_a_storm_of_force_error_switches_the_quiet_gain_off_until_calm() -> None:
    """The force error low-passed over 20 ms: beyond 5 times the noise (0.5 N) a storm, the
    default gain, until it has stayed within 2 times the noise (0.2 N) for 0.1 s. A new contact
    starts calm."""
    config = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=0.1))
    pl, dt = config.build_parameters()[4], config.dt_s
    s = np.zeros(inner.N_STATE)

    def run(error_N: float, seconds: float) -> list[bool]:
        quiet = []
        for _ in range(round(seconds / dt)):
            inner.track_storm(pl, s, error_N, True)
            quiet.append(inner.is_quiet(pl, s, 2.0, True, 3.0e5))
        return quiet

    assert all(run(0.45, 0.5))  # within the storm band, however long
    s[:] = 0.0
    stormy = run(1.0, 0.1)
    # The low-pass (20 ms) reaches 0.5 N of a 1 N step after ln 2 x 20 ms = 14 ms.
    assert stormy.index(False) == pytest.approx(0.02 * np.log(2.0) / dt, abs=1.5)
    assert not any(stormy[20:])
    back = run(0.0, 0.3)
    # Within 0.2 N after ln 5 x 20 ms = 32 ms, then 0.1 s calm.
    assert back.index(True) == pytest.approx((0.02 * np.log(5.0) + 0.1) / dt, abs=2.5)
    assert all(back[back.index(True) :])
    run(1.0, 0.1)
    inner.track_storm(pl, s, 0.0, False)  # a loss ends it
    assert inner.is_quiet(pl, s, 2.0, True, 3.0e5)
