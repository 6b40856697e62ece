"""The supervisor's receding-surface rules, on its kernels and in the closed loop.

A contact that fades out (neither a lift-off nor a throw) while the surface's recession rate
(y - F / k, low-passed) is above its noise and the piston goes deeper was lost to a surface
that receded faster than the loop followed: the search then starts at once, at the recession
rate plus the measured impact speed, instead of holding where the contact was lost; at the
re-contact the secant before the loss is the start (re-measured after 0.5 N) and the rate is
re-measured across the loss (the law starts its surface velocity from it). Each rule is
checked sample by sample, then in the closed loop on "receding 2 mm/s, k_e 30000, F_d 2"
with it switched off in the parameter vector.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table

K_E = 3.0e4  # the surface [N/m]
V_E = 2.0e-3  # its recession rate [m/s]
DT = 1.0e-3  # the default controller's sample time [s]

Supervisor = Callable[..., tuple[np.ndarray, np.ndarray]]  # the conftest's fixtures
InContact = Callable[..., tuple[np.ndarray, np.ndarray, float]]
LiftOff = Callable[..., float]
SwitchSupervisor = Callable[[dict[int, float]], None]


def _fade(p: np.ndarray, s: np.ndarray, y: float, v_piston: float) -> float:
    """F_d 2 N on K_E, then the surface recedes at V_E with the piston going deeper at
    v_piston [m/s] until the force fades out of contact; returns the piston [m]."""
    y_e = y - 2.0 / K_E
    for _ in range(200):
        y_e += V_E * DT
        y += v_piston * DT
        sup.observe_contact(p, s, max(K_E * (y - y_e), 0.0), y)
        if s[sup.S_CONTACT] < 0.5:
            break
    assert s[sup.S_CONTACT] == 0.0
    return y


def test_a_fade_on_a_receding_surface_is_told_from_a_softer_surface_and_a_lift_off(
    in_contact: InContact, lift_off: LiftOff, supervisor: Supervisor
) -> None:
    p, s, y = in_contact(K_E, 2.0)
    _fade(p, s, y, 0.5e-3)
    assert s[sup.S_LIFTED] == 0.0
    assert s[sup.S_FADED] == 1.0
    assert s[sup.S_V_RECEDE] == pytest.approx(V_E, rel=0.3)
    # The piston still (a surface gone softer, or one the loop did not follow): no fade.
    p, s, y = in_contact(K_E, 2.0)
    _fade(p, s, y, 0.0)
    assert s[sup.S_FADED] == 0.0
    # A lift-off (the force fell at once) is not a fade.
    p, s = supervisor()
    lift_off(p, s)
    assert s[sup.S_LIFTED] == 1.0
    assert s[sup.S_FADED] == 0.0
    # A rate inside its noise (switched off: infinite noise) is no fade.
    p, s, y = in_contact(K_E, 2.0)
    p[sup.P_RECEDE_NOISE] = math.inf
    _fade(p, s, y, 0.5e-3)
    assert s[sup.S_FADED] == 0.0


def _search(p: np.ndarray, s: np.ndarray, y: float, samples: int = 50) -> float:
    """The reference after `samples` of a law that asks to go deeper, nothing touching."""
    y_r = s[sup.S_Y_R] = y
    for _ in range(samples):
        sup.observe_contact(p, s, 0.0, y)
        y_r = sup.supervise_reference(p, s, y + 1.0, 0.0, y, 2.0, 2.0)
    return y_r


def test_after_a_fade_the_search_starts_at_once_faster_than_the_surface(
    in_contact: InContact,
) -> None:
    p, s, y = in_contact(K_E, 2.0)
    y = _fade(p, s, y, 0.5e-3)
    rate = s[sup.S_V_RECEDE]
    closing = sup.measured_impact_speed(p, s, 2.0)
    y_r = _search(p, s, y)
    speed = (y_r - y) / (50 * DT)
    assert speed == pytest.approx(rate + closing, rel=1e-6)
    assert speed > V_E + closing * 0.5
    # Without the rule: the hold where the contact was lost (creeping the impact margin on
    # the stiffest surface at most).
    p, s, y = in_contact(K_E, 2.0)
    p[sup.P_RECEDE_NOISE] = math.inf
    y = _fade(p, s, y, 0.5e-3)
    y_r = _search(p, s, y)
    assert y_r <= s[sup.S_Y_LAST] + p[sup.P_HOLD_CREEP] + 1e-12


def test_a_re_contact_after_a_fade_starts_from_the_secant_and_the_rate_across_the_loss(
    in_contact: InContact,
) -> None:
    p, s, y = in_contact(1.5 * K_E, 2.0)  # a secant 50 % too stiff
    y = _fade(p, s, y, 0.5e-3)
    y_loss, f_loss = s[sup.S_Y_LAST], s[sup.S_F_LAST]
    lost_s = 0.05
    for _ in range(round(lost_s / DT) - 1):
        sup.observe_contact(p, s, 0.0, y)
    # The surface went on at V_E from where the last sample put it: met 1.2 N deep.
    y_e = y_loss - f_loss / K_E + V_E * lost_s
    y_on = y_e + 1.2 / K_E
    assert sup.observe_contact(p, s, 1.2, y_on)
    assert s[sup.S_K_SECANT] == 1.5 * K_E  # to start from, re-measured after 0.5 N
    assert s[sup.S_SECANT_SET] == 0.0
    # y - F / k_s at both ends: the wrong secant nearly cancels, but for the 0.7 N between
    # the two forces (7.8 um over 50 ms: 8 %; read in contact, a 50 % stiff secant reads the
    # whole force change 33 % short).
    assert sup.resumed_surface_velocity(s) == pytest.approx(V_E, rel=0.1)
    # A contact that began after no fade: the default secant, and no rate for the law.
    p, s, y = in_contact(1.5 * K_E, 2.0)
    p[sup.P_RECEDE_NOISE] = math.inf
    y = _fade(p, s, y, 0.5e-3)
    for _ in range(49):
        sup.observe_contact(p, s, 0.0, y)
    assert sup.observe_contact(p, s, 1.2, y_on)
    assert s[sup.S_K_SECANT] == p[sup.P_K_START]
    assert sup.resumed_surface_velocity(s) == 0.0


def _receding_error_N(switch_supervisor: SwitchSupervisor, plant: str, seed: int) -> float:
    """The situation's max abs error after a fade [N], the rules switched."""
    name = "receding 2 mm/s, k_e 30000, F_d 2"
    case = next(c for c in build_cases() if c.situation == "moving surface" and c.name == name)
    trace = parse_scenario(build_scenario_table(case, plant, seed), "<receding>").simulate()
    return next(t.value for t in case.judge(trace) if t.name.startswith("max abs error"))


@pytest.mark.parametrize("plant", ["stated", "nonlinear"])
def test_a_surface_receding_faster_than_the_loop_is_followed_again(
    switch_supervisor: SwitchSupervisor, plant: str
) -> None:
    assert _receding_error_N(switch_supervisor, plant, 0) <= 1.0  # the bound
    switch_supervisor({sup.P_RECEDE_NOISE: math.inf})
    assert _receding_error_N(switch_supervisor, plant, 0) >= 1.9  # contact lost: F_d off
