"""The supervisor's secant stiffness re-measured in contact, on the `observe_contact` kernel.

Checked sample by sample; the situations they are for (a surface approaching at 2 mm/s, whose
force rise with the piston nearly still read k_max; one receding, read as a softer surface) are
in test_situations.py.
"""

from __future__ import annotations

import numpy as np

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup


def _in_contact(k_s: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Supervisor parameters, a state in contact at 10 N with secant k_s, the piston [m]."""
    ps = ForceController(ControllerConfig()).parameters[3]
    ss = np.zeros(sup.N_STATE)
    sup.reset_supervisor(ps, ss, 0.0)
    y = 0.0023
    sup.observe_contact(ps, ss, 10.0, y)  # onset
    ss[sup.S_K_SECANT], ss[sup.S_SECANT_SET] = k_s, 1.0
    return ps, ss, y


def _secant_after_rise(k_s: float, rise_N: float, travel_m: float) -> float:
    """The secant after the force rose by rise_N over 10 samples as the piston went travel_m
    deeper [N/m]."""
    ps, ss, y = _in_contact(k_s)
    for i in range(1, 11):
        sup.observe_contact(ps, ss, 10.0 + rise_N * i / 10, y + travel_m * i / 10)
    return float(ss[sup.S_K_SECANT])


def test_a_re_measured_secant_moves_by_at_most_its_ratio() -> None:
    # 3 N over 1 um (a surface that rose under a nearly still piston): the plain secant is
    # 3e6, clamped to the range's 3e5; limited, it is 3 times the last.
    k_s = _secant_after_rise(3.0e4, 3.0, 1.0e-6)
    np.testing.assert_allclose(k_s, sup.SECANT_RATIO * 3.0e4)
    assert k_s < ForceController(ControllerConfig()).parameters[3][sup.P_K_HIGH]
    # Softer by more than the ratio (3 N over 1 mm: 3000 N/m): a third of the last.
    np.testing.assert_allclose(_secant_after_rise(3.0e4, 3.0, 1.0e-3), 3.0e4 / sup.SECANT_RATIO)
    # Within the ratio the measurement is taken as it is.
    np.testing.assert_allclose(_secant_after_rise(3.0e4, 3.0, 50.0e-6), 6.0e4)


def test_the_first_secant_of_a_contact_is_not_limited() -> None:
    ps, ss, y = _in_contact(3.0e4)
    ss[sup.S_SECANT_SET] = 0.0  # not measured yet in this contact (as after an onset)
    for i in range(1, 11):
        sup.observe_contact(ps, ss, 10.0 + 0.1 * i, y + 0.2e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], ps[sup.P_K_HIGH])  # 1 N / 2 um, clamped


def test_a_surface_that_reads_softer_sets_the_secant_at_most_its_ratio_softer() -> None:
    # The force falls 2.1 N while the piston goes 7 um deeper (a receding surface, or a softer
    # one): at most the default (3000 N/m), but at most 3 times softer.
    ps, ss, y = _in_contact(3.0e4)
    for i in range(1, 8):
        sup.observe_contact(ps, ss, 10.0 - 0.3 * i, y + 1.0e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], 3.0e4 / sup.SECANT_RATIO)
    assert ps[sup.P_K_START] < 3.0e4 / sup.SECANT_RATIO  # the rule, not the default, binds
    # The next re-measure is limited too: 2.5 N over 1 um (the surface came back up under
    # the piston) reads 3 times the last, not the range's 3e5 a fresh measurement would.
    f, y = 10.0 - 0.3 * 7, y + 7.0e-6
    for i in range(1, 11):
        sup.observe_contact(ps, ss, f + 0.25 * i, y + 0.1e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], 3.0e4)
