"""The supervisor's lift-off rules, on its kernels and in the closed loop on 3e5 N/m.

A contact lost from at least twice the contact threshold in one sample is a lift-off: the
hold then does not creep, the valve vents the pressure force to the measured one within a
sample and never fills with the piston at or beyond the hold; a pad found more than the lead
above the reference within the throw window after the loss was thrown, not lifted. Each rule
is checked sample by sample on `observe_contact`, `supervise_reference` and
`supervise_valve`, then in the closed loop with it switched off in the parameter vector; the
lift-off situations (3e3-3e5 N/m, both plants, 5 noise seeds) are in test_situations.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table

Y0 = 0.002  # the surface [m] (the conftest's lift_off fixture: SURFACE_M)
MARGIN_N = 5.0
K_MAX = 3.0e5

Supervisor = Callable[..., tuple[np.ndarray, np.ndarray]]  # the conftest's fixtures
LiftOff = Callable[..., float]
SwitchSupervisor = Callable[[dict[int, float]], None]  # the conftest's fixture


def _observe(p: np.ndarray, s: np.ndarray, samples: Iterator[tuple[float, float]]) -> None:
    for f, y in samples:
        sup.observe_contact(p, s, f, y)


def test_a_lift_off_is_told_from_a_fading_force_and_from_a_throw(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    p, s = supervisor()
    lift_off(p, s)
    assert s[sup.S_CONTACT] == 0.0
    assert s[sup.S_LIFTED] == 1.0
    # A force that fades through the threshold (a surface gone softer under the pad).
    p, s = supervisor()
    _observe(p, s, iter([(f, Y0) for f in (1.5, 1.2, 0.9, 0.7, 0.55, 0.4)]))
    assert s[sup.S_CONTACT] == 0.0
    assert s[sup.S_LIFTED] == 0.0
    # Thrown off a surface that jumped stiffer: 12 N lost in the last sample in contact.
    p, s = supervisor()
    forces = (10.0, 30.0, 20.0, 8.0, 0.0)
    positions = (2.10e-3, 2.09e-3, 2.06e-3, 2.03e-3, 2.00e-3)
    _observe(p, s, zip(forces, positions, strict=True))
    assert s[sup.S_CONTACT] == 0.0
    assert s[sup.S_LIFTED] == 0.0
    # Switched off: no loss is a lift-off.
    p, s = supervisor()
    p[sup.P_LIFT_OFF_N] = math.inf
    lift_off(p, s)
    assert s[sup.S_LIFTED] == 0.0


def _hold(p: np.ndarray, s: np.ndarray, y: float, samples: int = 100) -> float:
    """The reference after `samples` of a law that asks to go deeper, nothing touching."""
    y_r = s[sup.S_Y_R]
    for _ in range(samples):
        sup.observe_contact(p, s, 0.0, y)
        y_r = sup.supervise_reference(p, s, y + 1.0, 0.0, y, 10.0, 10.0)
    return y_r


def test_after_a_lift_off_the_hold_does_not_creep(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    p, s = supervisor()
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last
    assert _hold(p, s, y_last) == pytest.approx(y_last, abs=1e-12)
    assert s[sup.S_HOLDING] == 1.0
    # Any other loss (and a lift-off with the rule off) creeps margin / k_max deeper:
    # 5 N on a 3e5 N/m surface that comes back where it was.
    p, s = supervisor()
    p[sup.P_LIFT_OFF_N] = math.inf
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last
    assert _hold(p, s, y_last) == pytest.approx(y_last + MARGIN_N / K_MAX, abs=1e-12)
    assert s[sup.S_HOLDING] == 0.0


def test_a_pad_pushed_far_up_soon_after_the_loss_was_thrown_not_lifted(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    p, s = supervisor()
    dt, lead = p[sup.P_DT], p[sup.P_LEAD]
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last
    assert s[sup.S_LIFTED] == 1.0
    # 5 ms after the loss the piston is 1.5 leads above the reference: a surface that leaves
    # the pad does not push it up, a soft surface's spring does. A throw: no lift-off's hold,
    # and the way back is the one after a throw (as fast as the friction can brake).
    for _ in range(4):
        sup.observe_contact(p, s, 0.0, y_last)
    y = y_last - 1.5 * lead
    y_r = sup.supervise_reference(p, s, y_last + 1.0, 0.0, y, 10.0, 10.0)
    assert s[sup.S_THROWN] == 1.0
    assert s[sup.S_LIFTED] == 0.0
    brake = sup.BRAKE_SHARE * p[sup.P_BRAKE_RATE] * (y_last - y)  # 25 mm/s, under the free speed
    assert brake < p[sup.P_FREE_SPEED]
    assert (y_r - y) / dt == pytest.approx(brake)
    # Later than the throw window, a piston that far up is no evidence of a throw: the
    # lift-off's hold stands and the reference comes back at the approach speed.
    p, s = supervisor()
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last
    while s[sup.S_T_LOST] < sup.THROW_WINDOW_S:
        sup.observe_contact(p, s, 0.0, y_last)
    y_r = sup.supervise_reference(p, s, y_last + 1.0, 0.0, y, 10.0, 10.0)
    assert s[sup.S_LIFTED] == 1.0
    assert s[sup.S_THROWN] == 0.0
    assert (y_r - y) / dt <= p[sup.P_APPROACH_SPEED] * (1.0 + 1e-9)


def test_a_lift_off_with_the_reference_ahead_of_the_piston_stays_a_lift_off(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    # The law's reference 1.5 leads deeper than the piston, which stays where the surface
    # left it: the piston was not pushed up, the lift-off's hold stands (no search).
    p, s = supervisor()
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last + 1.5 * p[sup.P_LEAD]
    for _ in range(4):
        sup.observe_contact(p, s, 0.0, y_last)
    y_r = sup.supervise_reference(p, s, y_last + 1.0, 0.0, y_last, 10.0, 10.0)
    assert s[sup.S_LIFTED] == 1.0
    assert s[sup.S_THROWN] == 0.0
    assert y_r == pytest.approx(y_last, abs=1e-12)


def _valve(p: np.ndarray, s: np.ndarray, u: float, f_p: float, y: float) -> float:
    return sup.supervise_valve(p, s, u, 10.0, 0.0, f_p, 0.0, y)


def test_after_a_lift_off_the_valve_vents_within_a_sample_and_does_not_fill(
    supervisor: Supervisor, lift_off: LiftOff
) -> None:
    p, s = supervisor()
    y_last = lift_off(p, s)
    s[sup.S_Y_R] = y_last
    _hold(p, s, y_last, 1)
    g, dt = p[sup.P_GAIN], p[sup.P_DT]
    # 10 N of pressure force and nothing touching: the command that takes F_p to 0 in dt
    # (the law asked to fill).
    assert _valve(p, s, 0.5, 10.0, y_last) == pytest.approx(-10.0 / dt / g)
    # Vented (the observer's F_p 0.4 N under the truth, the friction's share): no fill at
    # the hold, a fill of the chamber's stiffness times the distance short of it.
    assert _valve(p, s, 0.5, -0.4, y_last) == 0.0
    assert _valve(p, s, -0.2, -0.4, y_last) == -0.2
    short = 20e-6
    expected = (p[sup.P_CHAMBER] * short + 0.4) / dt / g
    assert _valve(p, s, 0.5, -0.4, y_last - short) == pytest.approx(expected)
    # Switched off: the vent; the law's fill is only bounded by the force cap.
    p[sup.P_VENT_RATE] = 0.0
    assert _valve(p, s, -0.01, 10.0, y_last) == -0.01
    s[sup.S_HOLDING] = 0.0
    assert _valve(p, s, 0.5, -0.4, y_last) == pytest.approx(p[sup.P_LAMBDA] * 15.4 / g)


def _re_contact_peak_N(
    switch_supervisor: SwitchSupervisor, plant: str, length_s: float, switch: dict[int, float]
) -> float:
    """Noise-free re-contact peak above F_d after a lift-off at 3e5 N/m, rules switched."""

    switch_supervisor(switch)
    name = f"{length_s:g} s at k_e 300000, back 0 mm deeper"
    case = next(c for c in build_cases() if c.situation == "lift-off" and c.name == name)
    table = build_scenario_table(case, plant, 0)
    table["sensor"]["noise_rms_N"] = 0.0
    trace = parse_scenario(table, "<lift-off>").simulate()
    back = trace.t_s >= 2.0 + length_s
    return float(np.max(trace.f_contact_N[back])) - 10.0


@pytest.mark.parametrize(
    ("plant", "length_s", "switch", "rules_off_N"),
    [
        # All three rules off (no loss is a lift-off): the piston held 16.7 um deeper, the
        # nonlinear one crept a further 30-40 um on residual pressure and noise-free fills.
        ("stated", 0.02, {sup.P_LIFT_OFF_N: math.inf}, 6.5),
        ("nonlinear", 10.0, {sup.P_LIFT_OFF_N: math.inf}, 8.0),
        # The vent off: the 10 N of pressure throws the piston 20-30 um deeper.
        ("nonlinear", 0.02, {sup.P_VENT_RATE: 0.0}, 6.0),
    ],
)
def test_the_rules_keep_a_re_contact_on_the_stiffest_surface_within_the_margin(
    switch_supervisor: SwitchSupervisor,
    plant: str,
    length_s: float,
    switch: dict[int, float],
    rules_off_N: float,
) -> None:
    assert _re_contact_peak_N(switch_supervisor, plant, length_s, {}) <= MARGIN_N - 0.5
    assert _re_contact_peak_N(switch_supervisor, plant, length_s, switch) > rules_off_N


@pytest.mark.parametrize("sample_rate_hz", [0.0, 200.0])
def test_a_lift_off_from_the_top_stop_re_contacts_within_the_margin(
    sample_rate_hz: float,
) -> None:
    """The surface pushes the pad onto the top stop (0.45 mm beyond it: 13.5 N on 3e4 N/m),
    holds 1 s, leaves for 20 ms and comes back (nonlinear cylinder, F_d 10 N, 20 seeds). With
    the observer's stop bound applied before the sample's command the pressure force's
    estimate fell with the force and nothing was vented: 18.3 N (review of session 7)."""
    table = {
        "scenario": {"duration_s": 4.0},
        "plant": {"model": "nonlinear"},
        "sensor": {"noise_rms_N": 0.1, "sample_rate_hz": sample_rate_hz},
        "environment": {
            "stiffness_N_per_m": 3.0e4,
            "position_times_s": [0.0, 2.0, 2.05, 3.0, 3.0, 3.02, 3.02],
            "position_m": [Y0, Y0, -0.00045, -0.00045, 0.05, 0.05, -0.00045],
            "position_interpolation": "linear",
        },
        "setpoint": {"force_N": 10.0},
        "controller": {"force_limit_N": 50.0},
    }
    peaks = []
    for seed in range(20):
        table["sensor"]["seed"] = seed
        trace = parse_scenario(table, "<top stop>").simulate()
        peaks.append(float(np.max(trace.f_contact_N[trace.t_s >= 3.02])))
    assert max(peaks) <= 10.0 + MARGIN_N, peaks
