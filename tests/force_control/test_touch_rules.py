"""The supervisor's touch test: after a loss of contact, does the pad still touch a surface?

A one-sided CUSUM of the measured force against 0 (`detect_touch`): a surface that went 100x
softer under the still pad is pressed with F_d / 100 (0.04 N at F_d 4, under 0.1 N of noise),
which the 50 ms mean against 0.15 N it replaced could not tell from nothing, and the hold after
a lift-off waited its 10 s. Checked sample by sample on `observe_contact` and
`supervise_reference` (found, not found in noise alone over a 10 s hold, restarted at each
loss), then in the closed loop on the table's 1e5 -> 1e3 N/m drop with the test switched off.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from force_control import ControllerConfig, ForceSensorParams
from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table, evaluate

K_E = 3.0e5  # [N/m]
F_D = 10.0  # [N]
NOISE_N = 0.1  # the table's force noise [N]
DT = 1.0e-3  # the controller's sample [s]
NOISY = ControllerConfig(sensor=ForceSensorParams(noise_rms_N=NOISE_N))

Supervisor = Callable[..., tuple[np.ndarray, np.ndarray]]  # the conftest's fixtures
LiftOff = Callable[..., float]
SwitchSupervisor = Callable[[dict[int, float]], None]  # the conftest's fixture


def _lose_contact(lift_off: LiftOff, p: np.ndarray, s: np.ndarray) -> float:
    """F_D on K_E, then the force falls at once (a lift-off): the last position in contact."""
    y = lift_off(p, s, F_D, K_E)
    s[sup.S_Y_R] = y
    assert s[sup.S_LIFTED] == 1.0
    return y


def _after_loss(p: np.ndarray, s: np.ndarray, y: float, forces: np.ndarray) -> tuple[float, float]:
    """Feed the measured forces with the piston still at y, the law asking to go deeper.

    Returns the time the touch was found (inf: never) [s] and the last reference [m].
    """
    found, y_r = math.inf, s[sup.S_Y_R]
    for i, f in enumerate(forces):
        sup.observe_contact(p, s, float(f), y)
        y_r = sup.supervise_reference(p, s, y + 1.0, f, y, F_D, F_D)
        if s[sup.S_TOUCHING] > 0.5 and math.isinf(found):
            found = (i + 1) * DT
    return found, y_r


@pytest.mark.parametrize(("touch_N", "within_s"), [(0.02, 1.5), (0.04, 0.5), (0.3, 0.06)])
def test_a_pad_still_touching_under_the_threshold_is_found_and_searched_from(
    touch_N: float, within_s: float, supervisor: Supervisor, lift_off: LiftOff
) -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        p, s = supervisor(NOISY)
        y_last = _lose_contact(lift_off, p, s)
        forces = touch_N + NOISE_N * rng.standard_normal(int(within_s / DT))
        found, y_r = _after_loss(p, s, y_last, forces)
        assert found <= within_s
        assert y_r > y_last  # searching deeper, not held
    # Switched off (no alarm): the hold after a lift-off, at the last position in contact.
    p, s = supervisor(NOISY)
    p[sup.P_TOUCH_ALARM_N] = math.inf
    y_last = _lose_contact(lift_off, p, s)
    forces = 0.04 + NOISE_N * rng.standard_normal(2000)
    assert _after_loss(p, s, y_last, forces) == (math.inf, pytest.approx(y_last, abs=1e-12))
    # The 50 ms mean the test replaced never passed its 0.15 N on 0.04 N of touch.
    mean, alpha = 0.0, -math.expm1(-DT / sup.TOUCH_TIME_S)
    for f in forces:
        mean += alpha * (f - mean)
        assert mean <= 0.15


@pytest.mark.parametrize("sample_rate_hz", [0.0, 250.0])
def test_noise_alone_is_no_touch_over_a_ten_second_hold(
    sample_rate_hz: float, supervisor: Supervisor, lift_off: LiftOff
) -> None:
    """0.1 N of white noise, read every sample or held over 4 samples (its sum's variance 4x,
    which the alarm takes from the sensor's lag): the hold stays where the contact was lost."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        p, s = supervisor(NOISY)
        if sample_rate_hz > 0.0:
            sensor = ForceSensorParams(noise_rms_N=NOISE_N, sample_rate_hz=sample_rate_hz)
            lag = -math.expm1(-DT / sensor.compute_lag_s(1.0 / DT))
            sup.build_touch_test(p, DT, lag, NOISE_N)
        y_last = _lose_contact(lift_off, p, s)
        hold = round(1.0 / (DT * sample_rate_hz)) if sample_rate_hz > 0.0 else 1
        n = round(p[sup.P_SEARCH_DELAY] / DT) - 10  # the hold, short of its search
        noise = np.repeat(NOISE_N * rng.standard_normal(n // hold + 1), hold)[:n]
        found, y_r = _after_loss(p, s, y_last, noise)
        assert math.isinf(found)
        assert y_r == pytest.approx(y_last, abs=1e-12)


def test_the_touch_test_counts_from_each_loss(supervisor: Supervisor, lift_off: LiftOff) -> None:
    p, s = supervisor(NOISY)
    y_last = _lose_contact(lift_off, p, s)
    found, _ = _after_loss(p, s, y_last, np.full(200, 0.3))
    assert found <= 0.05
    # In contact again, then lost again: nothing touches now.
    for f in (F_D,) * 5 + (0.0,):
        sup.observe_contact(p, s, f, y_last)
    assert s[sup.S_TOUCHING] == 0.0
    found, _ = _after_loss(p, s, y_last, np.zeros(1000))
    assert math.isinf(found)


def _drop_settle_s(
    switch_supervisor: SwitchSupervisor, plant: str, switch: dict[int, float]
) -> float:
    """Worst settle (5 seeds) after the table's 1e5 -> 1e3 N/m drop at F_d 4, rules switched."""

    switch_supervisor(switch)
    name = "x0.01 at k_e 100000, F_d 4, over 0 ms"
    case = next(c for c in build_cases() if c.situation == "stiffness change" and c.name == name)
    targets = {t.name: t.value for t in evaluate(case, plant)}
    return targets["settle ±0.5 N [s]"]


@pytest.mark.parametrize("plant", ["stated", "nonlinear"])
def test_a_hundred_times_softer_surface_is_followed_within_a_second(
    switch_supervisor: SwitchSupervisor, plant: str
) -> None:
    assert _drop_settle_s(switch_supervisor, plant, {}) <= 1.0
    # Without the touch test the 0.04 N left is taken for a lift-off: held for 10 s.
    assert math.isinf(_drop_settle_s(switch_supervisor, plant, {sup.P_TOUCH_ALARM_N: math.inf}))


def test_a_lift_off_on_the_stiffest_surface_still_re_contacts_within_the_margin() -> None:
    """The table's 10 s lift-off at 3e5 N/m (both plants, 5 seeds): noise alone over the hold
    never sent the piston deeper."""
    case = next(
        c
        for c in build_cases()
        if c.situation == "lift-off" and c.name == "10 s at k_e 300000, back 0 mm deeper"
    )
    for plant in ("stated", "nonlinear"):
        for seed in range(5):
            trace = parse_scenario(build_scenario_table(case, plant, seed), "<lift>").simulate()
            back = trace.t_s >= 12.0
            assert float(np.max(trace.f_contact_N[back])) <= F_D + 5.0


def test_a_touch_is_searched_from_at_the_impact_speed_of_the_stiffness_measured(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    """1e5 N/m measured before the loss: sqrt(3e5 / 1e5) times the approach speed (F_d 10 N,
    over the margin: not scaled down), where the hold's search after 10 s uses the approach
    speed."""
    p, s = supervisor(NOISY)
    y_last = _lose_contact(lift_off, p, s)
    s[sup.S_K_SECANT] = 1.0e5
    found, y_r = _after_loss(p, s, y_last, np.full(100, 0.3))
    assert found <= 0.05
    before = y_r
    _, y_r = _after_loss(p, s, before, np.full(100, 0.3))
    speed = p[sup.P_APPROACH_SPEED] * math.sqrt(3.0)
    assert sup.measured_impact_speed(p, s, F_D) == pytest.approx(speed)
    assert y_r - before == pytest.approx(100 * DT * speed, rel=1e-9)
