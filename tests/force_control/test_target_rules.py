"""Eq. 25's target in the adaptive law when k_e_hat is far softer than the measured secant.

Checked on `adaptive_step` itself; the holds it is for (F_d = 2 N on 3e4-3e5 N/m with k_e_hat
starting at its 200 N/m floor, where it stays) are in test_situations.py.
"""

from __future__ import annotations

import numpy as np

from force_control import ControllerConfig, ForceController
from force_control import _adaptive_law as ada

K_S = 3.0e5  # the secant the supervisor measured [N/m]
F_D = 2.0


def _step(k_hat: float, f: float, y: float) -> np.ndarray:
    """One contact sample at F_d = 2 N with the base at the piston; k_e_hat's surface such that
    it predicts the measured force at y."""
    controller = ForceController(ControllerConfig())
    pa, pi = controller.parameters[2], controller.parameters[1]
    sa, si = np.zeros(ada.N_STATE), np.zeros(controller.state[1].size)
    ada.reset_adaptive(sa, k_hat, y - f / k_hat)
    sa[ada.S_Y_I], sa[ada.S_F_PREVIOUS], sa[ada.S_Y_PREVIOUS] = y, F_D, y
    ada.adaptive_step(pa, sa, pi, si, F_D, F_D, f, y, True, False, y, K_S, False, True, -1.0)
    return sa


def _estimated_force(s: np.ndarray, y: float) -> float:
    return float(s[ada.S_K_HAT] * (y - s[ada.S_Y_0]) - s[ada.S_KY_HAT])


def test_a_far_too_soft_estimate_gives_the_target_at_the_secants_stiffness() -> None:
    """k_e_hat = 200 N/m on a 3e5 N/m surface, 0.05 N over F_d: Eq. 25's target is 0.25 mm
    above the piston (the error over 200 N/m), so the pull takes its whole trust band (a relay on
    the error's sign); over k_s / 3 it is 0.5 um, and the pull is proportional."""
    y, f = 0.002, F_D + 0.05
    s = _step(200.0, f, y)
    assert s[ada.S_K_HAT] < 210.0
    expected = y + (F_D - _estimated_force(s, y)) * ada.TARGET_STIFFNESS_RATIO / K_S
    assert s[ada.S_Y_D] == expected
    assert -1.0e-6 < s[ada.S_Y_D] - y < 0.0
    eq25 = ada.surface_estimate(s) + F_D / s[ada.S_K_HAT]
    assert eq25 - y < -0.2e-3  # what Eq. 25 alone says


def test_an_estimate_within_the_ratio_or_stiffer_keeps_eq_25() -> None:
    y, f = 0.002, F_D + 0.05
    for k_hat in (K_S / 2.0, K_S, 3.0 * K_S):
        s = _step(k_hat, f, y)
        eq25 = ada.surface_estimate(s) + F_D / s[ada.S_K_HAT]
        assert s[ada.S_Y_D] == eq25
