"""The supervisor's first-contact rule: an impact on a stiff surface is loaded under the cap.

A first contact met with a secant of at least M (6 w)^2 (w the setpoint shaping's bandwidth)
is an impact: until the shaped setpoint is within 0.1 N of the one asked for, the pressure force
is held under the shaped setpoint while the measured force is above it, and the law's
reference is put back to the piston while that cap cuts the command. Checked sample by sample
on `observe_contact`, `supervise_valve` and `supervise_reference`, then in the closed loop with
the rule switched off in the parameter vector; the hold situations (500-3e5 N/m, both plants,
5 noise seeds) are in test_situations.py.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table

SwitchSupervisor = Callable[[dict[int, float]], None]  # the conftest's fixture

Y0 = 0.002  # the surface [m]
MASS_KG = 2.4  # Table I
SHAPING_RAD_S = 25.0  # ControllerConfig's default setpoint bandwidth


def _supervisor() -> tuple[np.ndarray, np.ndarray]:
    p = ForceController(ControllerConfig()).parameters[3].copy()
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    return p, s


def _first_contact(p: np.ndarray, s: np.ndarray, k_e: float) -> None:
    """The approach reaches the surface at 1 um per sample; the first sample over 1 N."""
    y = Y0 - 5e-6
    while True:
        f = max(k_e * (y - Y0), 0.0)
        sup.observe_contact(p, s, f, y)
        if s[sup.S_CONTACT] > 0.5:
            return
        y += 1e-6


def test_the_load_stiffness_is_set_by_the_shaping() -> None:
    p, _ = _supervisor()
    assert p[sup.P_LOAD_K] == pytest.approx(MASS_KG * (6.0 * SHAPING_RAD_S) ** 2)
    # Without the adaptive law the setpoint is not restarted at a contact: no loading.
    p = ForceController(ControllerConfig(adaptive=None)).parameters[3]
    assert p[sup.P_LOAD_K] == 0.0


@pytest.mark.parametrize(("k_e", "loading"), [(3.0e5, 1.0), (1.0e5, 1.0), (3.0e4, 0.0)])
def test_a_first_contact_on_a_stiff_surface_is_an_impact(k_e: float, loading: float) -> None:
    p, s = _supervisor()
    _first_contact(p, s, k_e)
    assert s[sup.S_LOADING] == loading
    # Switched off: never.
    p, s = _supervisor()
    p[sup.P_LOAD_K] = 0.0
    _first_contact(p, s, k_e)
    assert s[sup.S_LOADING] == 0.0


def test_a_re_contact_is_not_loaded() -> None:
    p, s = _supervisor()
    _first_contact(p, s, 3.0e5)
    s[sup.S_LOADING] = 0.0
    sup.observe_contact(p, s, 0.0, Y0)
    _first_contact(p, s, 3.0e5)
    assert s[sup.S_CONTACT] == 1.0
    assert s[sup.S_LOADING] == 0.0


def _valve(p: np.ndarray, s: np.ndarray, f: float, f_d: float = 1.2, f_p: float = 0.8) -> float:
    """The bound on a command of 1 V (the law asks to fill), the piston still."""
    return sup.supervise_valve(p, s, 1.0, f_d, 0.0, f_p, f, Y0)


def test_while_loading_the_pressure_force_is_held_under_the_shaped_setpoint() -> None:
    p, s = _supervisor()
    _first_contact(p, s, 3.0e5)
    g, lam = p[sup.P_GAIN], p[sup.P_LAMBDA]
    # The impact carries the force above the shaped setpoint (1.2 N): the fill is bounded by
    # F_p' <= lambda (F_d - F_p), not by F_d plus the 5 N margin.
    assert _valve(p, s, f=1.7) == pytest.approx(lam * (1.2 - 0.8) / g)
    assert s[sup.S_CAPPED] == 1.0
    # With the force under the shaped setpoint, the ordinary cap.
    assert _valve(p, s, f=1.0) == pytest.approx(lam * (1.2 + 5.0 - 0.8) / g)
    # Switched off (not loading): the ordinary cap whatever the force.
    s[sup.S_LOADING] = 0.0
    assert _valve(p, s, f=1.7) == pytest.approx(lam * (1.2 + 5.0 - 0.8) / g)


def test_while_loading_the_capped_reference_is_put_back_to_the_piston() -> None:
    p, s = _supervisor()
    _first_contact(p, s, 3.0e5)
    y = Y0 + 2e-6
    s[sup.S_Y_R] = y + 5e-6  # the reference ran ahead (a bounce on the approach)
    s[sup.S_CAPPED] = 1.0
    assert sup.supervise_reference(p, s, y + 6e-6, 1.5, y, 1.2, 2.0) == pytest.approx(y)
    # Not loading: the capped reference only does not run further ahead.
    s[sup.S_LOADING] = 0.0
    s[sup.S_Y_R] = y + 5e-6
    assert sup.supervise_reference(p, s, y + 6e-6, 1.5, y, 1.2, 2.0) == pytest.approx(y + 5e-6)


def test_the_loading_ends_near_the_setpoint_or_after_a_loss() -> None:
    p, s = _supervisor()
    _first_contact(p, s, 3.0e5)
    y = Y0 + 2e-6
    sup.supervise_reference(p, s, y, 1.5, y, 1.85, 2.0)
    assert s[sup.S_LOADING] == 1.0
    sup.supervise_reference(p, s, y, 1.5, y, 1.95, 2.0)
    assert s[sup.S_LOADING] == 0.0
    # A bounce off the surface on the first contact keeps it, a loss of 50 ms ends it.
    p, s = _supervisor()
    _first_contact(p, s, 3.0e5)
    dt = p[sup.P_DT]
    for _ in range(round(sup.TOUCH_TIME_S / dt) - 1):
        sup.observe_contact(p, s, 0.0, Y0)
        sup.supervise_reference(p, s, Y0 + 1.0, 0.0, Y0, 1.2, 2.0)
    assert s[sup.S_LOADING] == 1.0
    for _ in range(3):
        sup.observe_contact(p, s, 0.0, Y0)
        sup.supervise_reference(p, s, Y0 + 1.0, 0.0, Y0, 1.2, 2.0)
    assert s[sup.S_LOADING] == 0.0


def _first_contact_peak_N(switch_supervisor: SwitchSupervisor, plant: str, switch: bool) -> float:
    """Noise-free first-contact peak of F_d = 2 N on 3e5 N/m, the rule on or off."""
    switch_supervisor({} if switch else {sup.P_LOAD_K: 0.0})
    case = next(
        c for c in build_cases() if c.situation == "hold" and c.name == "k_e 300000, F_d 2, k0 200"
    )
    table = build_scenario_table(case, plant, 0)
    table["sensor"]["noise_rms_N"] = 0.0
    trace = parse_scenario(table, "<hold>").simulate()
    return float(np.max(trace.f_contact_N))


def test_the_rule_keeps_the_impact_on_the_stiffest_surface_under_the_setpoint(
    switch_supervisor: SwitchSupervisor,
) -> None:
    # The nonlinear cylinder meets the surface with the pressure force that moved the piston
    # against its Coulomb friction (0.92 N at 1.2 mm/s) and the inner loop filled against the
    # impact's deceleration: 2.57 N 21 ms after the contact (2.34 N since the friction
    # feedforward's kick at the impact, `_inner_loop.friction_feedforward`).
    assert _first_contact_peak_N(switch_supervisor, "nonlinear", True) <= 2.0 * 1.01
    assert _first_contact_peak_N(switch_supervisor, "nonlinear", False) > 2.0 * 1.15
    assert _first_contact_peak_N(switch_supervisor, "stated", True) <= 2.0 * 1.01
