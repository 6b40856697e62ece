"""The tracked stiffness raises the supervisor's secant when the surface stiffened unseen.

A surface that stiffens slowly under a held force (a pad crossing from board onto aluminium)
changes the force by less than a re-measure's step, so the secant, which scales the law's gain,
stays at the soft surface's and the loop rings. `raise_to_tracked` lets the tracker's lower
bound (k_t - TRACK_BOUND_SD sd) raise it when it is at least RAISE_RATIO stiffer; it never
lowers it and never acts on an estimate the tracker does not hold within TRACK_SHARE.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup


def _state(k_s: float, k_t: float, sd: float) -> tuple[np.ndarray, np.ndarray]:
    p = ForceController(ControllerConfig()).parameters[3].copy()
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    s[sup.S_K_SECANT], s[sup.S_T_K], s[sup.S_T_P_KK] = k_s, k_t, sd * sd
    return p, s


def test_a_confident_stiffer_tracker_raises_the_secant_to_its_lower_bound() -> None:
    p, s = _state(3000.0, 20000.0, 2000.0)
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == pytest.approx(20000.0 - sup.TRACK_BOUND_SD * 2000.0)


@pytest.mark.parametrize(
    ("k_s", "k_t", "sd"),
    [
        (3000.0, 7000.0, 500.0),  # stiffer, but under RAISE_RATIO x k_s: a softening's tail
        (20000.0, 3000.0, 300.0),  # softer: never lowered
        (3000.0, 20000.0, 6000.0),  # not known within TRACK_SHARE
    ],
)
def test_the_secant_stays_otherwise(k_s: float, k_t: float, sd: float) -> None:
    p, s = _state(k_s, k_t, sd)
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == k_s


def test_the_raise_stops_at_the_stiffness_range() -> None:
    p, s = _state(3000.0, 10.0 * p_high(), 0.01 * p_high())
    sup.raise_to_tracked(p, s)
    assert s[sup.S_K_SECANT] == p[sup.P_K_HIGH]


def p_high() -> float:
    return float(ForceController(ControllerConfig()).parameters[3][sup.P_K_HIGH])
