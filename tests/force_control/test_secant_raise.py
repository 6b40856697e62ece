"""The tracked stiffness raises the supervisor's secant when the surface stiffened unseen.

A surface that stiffens slowly under a held force (a pad crossing from board onto aluminium)
changes the force by less than a re-measure's step, so the secant, which scales the law's gain,
stays at the soft surface's and the loop rings. `raise_to_tracked` lets the tracker's lower
bound (k_t - TRACK_BOUND_SD sd) raise it when it is at least RAISE_RATIO stiffer; it never
lowers it, never acts on an estimate the tracker does not hold within TRACK_SHARE, and waits
RAISE_HOLDOFF_S after a softer reading. The situations it is for are the table's "stiffness
ramp" rows (test_situations.py).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup

InContact = Callable[..., tuple[np.ndarray, np.ndarray, float]]  # the conftest's fixture


def _state(k_s: float, k_t: float, sd: float) -> tuple[np.ndarray, np.ndarray]:
    """In contact with secant k_s, the tracker at k_t +- sd [N/m], long after any softening."""
    p = ForceController(ControllerConfig()).parameters[3].copy()
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    s[sup.S_K_SECANT], s[sup.S_T_K], s[sup.S_T_P_KK] = k_s, k_t, sd * sd
    s[sup.S_T_SOFTER] = 10.0
    return p, s


def test_a_confident_stiffer_tracker_raises_the_secant_to_its_lower_bound() -> None:
    p, s = _state(3000.0, 20000.0, 2000.0)
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == pytest.approx(20000.0 - sup.TRACK_BOUND_SD * 2000.0)


@pytest.mark.parametrize(
    ("k_s", "k_t", "sd"),
    [
        (3000.0, 4200.0, 200.0),  # stiffer, but its lower bound under RAISE_RATIO x k_s
        (20000.0, 3000.0, 300.0),  # softer: never lowered
        (3000.0, 20000.0, 6000.0),  # not known within TRACK_SHARE
    ],
)
def test_the_secant_stays_otherwise(k_s: float, k_t: float, sd: float) -> None:
    p, s = _state(k_s, k_t, sd)
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == k_s


def test_the_raise_stops_at_the_stiffness_range() -> None:
    high = float(ForceController(ControllerConfig()).parameters[3][sup.P_K_HIGH])
    p, s = _state(3000.0, 10.0 * high, 0.01 * high)
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == high


def _secant_after_fall(
    in_contact: InContact, k_s: float, fall_N: float, travel_m: float
) -> tuple[float, np.ndarray]:
    """The secant after the force fell by fall_N over 20 samples as the piston went travel_m
    deeper [N/m], and the state."""
    p, s, y = in_contact(k_s)
    for i in range(1, 21):
        sup.observe_contact(p, s, 10.0 - fall_N * i / 20, y + travel_m * i / 20)
    return float(s[sup.S_K_SECANT]), s


def test_a_softer_reading_restarts_the_holdoff_clock(in_contact: InContact) -> None:
    # 2.5 N fallen while the piston went 0.3 mm deeper: read softer (at most SECANT_RATIO) ...
    k_s, s = _secant_after_fall(in_contact, 21655.0, 2.5, 0.3e-3)
    np.testing.assert_allclose(k_s, 21655.0 / sup.SECANT_RATIO)
    # ... and the tracker may not raise it back for a while: the clock restarted at the reading.
    assert s[sup.S_T_SOFTER] < 0.1 * sup.RAISE_HOLDOFF_S
    # A fall under the re-measure's step reads nothing and the clock runs on.
    k_s, s = _secant_after_fall(in_contact, 21655.0, 1.5, 0.3e-3)
    assert k_s == 21655.0
    assert s[sup.S_T_SOFTER] > 0.015


def test_a_softer_reading_holds_the_raise_off() -> None:
    p, s = _state(3000.0, 20000.0, 2000.0)
    s[sup.S_T_SOFTER] = 0.5 * sup.RAISE_HOLDOFF_S
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == 3000.0
    s[sup.S_T_SOFTER] = sup.RAISE_HOLDOFF_S
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] > 3000.0
