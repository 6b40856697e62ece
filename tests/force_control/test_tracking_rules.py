"""The secant's rule after a force change against the motion, and the adaptive law's anti-windup.

Both are checked on the kernels themselves, sample by sample; the situations they are for (a
surface moving at 2 mm/s, a 10x stiffening) are in test_situations.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _adaptive_law as ada
from force_control import _supervisor as sup


def _supervisor_in_contact(k_s: float) -> tuple[np.ndarray, np.ndarray]:
    p = ForceController(ControllerConfig()).parameters[3]
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.002)
    assert sup.observe_contact(p, s, 10.0, 0.002)  # onset
    s[sup.S_K_SECANT], s[sup.S_SECANT_SET] = k_s, 1.0
    return p, s


def _walk(p: np.ndarray, s: np.ndarray, df: float, dy: float) -> None:
    """From where the secant's present window began, by (df, dy) in 20 samples."""
    f0, y0 = s[sup.S_F_ONSET], s[sup.S_Y_ONSET]
    for x in np.linspace(0.05, 1.0, 20):
        sup.observe_contact(p, s, f0 + x * df, y0 + x * dy)


def test_after_a_change_against_the_motion_the_secant_falls_by_half_at_most() -> None:
    p, s = _supervisor_in_contact(3.0e4)
    # The surface recedes: the force falls 2.1 N while the piston creeps 1 µm deeper.
    _walk(p, s, -2.1, 1e-6)
    assert s[sup.S_AGAINST] == 1.0
    assert s[sup.S_K_SECANT] == 3.0e4  # no value from a change against the motion
    # The piston follows the surface: 0.6 N back over 0.6 mm would read 1000 N/m.
    _walk(p, s, 0.6, 0.6e-3)
    assert s[sup.S_K_SECANT] == pytest.approx(1.5e4)
    assert s[sup.S_AGAINST] == 0.0  # that change was in the sense of the motion
    # Back to 2 N windows: 1.5 N more at 1000 N/m changes nothing yet.
    _walk(p, s, 1.5, 1.5e-3)
    assert s[sup.S_K_SECANT] == pytest.approx(1.5e4)


def test_a_stiffness_drop_is_found_in_two_windows() -> None:
    p, s = _supervisor_in_contact(3.0e4)
    _walk(p, s, -9.0, 0.0)  # 3e4 -> 3000 N/m under a standing piston
    assert s[sup.S_AGAINST] == 1.0
    _walk(p, s, 0.6, 0.6 / 3000.0)  # the new surface loads at 3000 N/m
    assert s[sup.S_K_SECANT] == pytest.approx(1.5e4)
    _walk(p, s, 2.1, 2.1 / 3000.0)
    assert s[sup.S_K_SECANT] == pytest.approx(3000.0)


def test_without_a_change_against_the_motion_the_secant_falls_at_once() -> None:
    p, s = _supervisor_in_contact(3.0e4)
    _walk(p, s, 2.1, 2.1 / 3000.0)
    assert s[sup.S_K_SECANT] == pytest.approx(3000.0)


def _adaptive_step(f: float, y: float, base: float, v_s: float) -> np.ndarray:
    controller = ForceController(ControllerConfig())
    pa, pi = controller.parameters[2], controller.parameters[1]
    sa, si = np.zeros(ada.N_STATE), np.zeros(controller.state[1].size)
    ada.reset_adaptive(sa, 3.0e4, 0.002)
    sa[ada.S_Y_I], sa[ada.S_V_S], sa[ada.S_F_PREVIOUS] = base, v_s, 10.0
    ada.adaptive_step(pa, sa, pi, si, 10.0, f, y, True, False, base, 3.0e4)
    return sa


def test_pressing_too_hard_with_the_base_ahead_of_the_piston_unwinds_the_law() -> None:
    y = 0.00205
    wound = _adaptive_step(15.0, y, y + 0.2e-3, -1.0e-3)  # 5 N over F_d, base 0.2 mm deep
    assert wound[ada.S_V_S] == -1.0e-3  # v_s holds
    assert abs(wound[ada.S_Y_I] - y) < 0.01e-3  # the base is back at the piston
    # 1 N over F_d (under the 2 N threshold): the ordinary type-2 step, base stays deep.
    normal = _adaptive_step(11.0, y, y + 0.2e-3, -1.0e-3)
    assert normal[ada.S_V_S] < -1.0e-3
    assert normal[ada.S_Y_I] > y + 0.19e-3
    # Base behind the piston: nothing to unwind, v_s integrates the 4 N.
    behind = _adaptive_step(14.0, y, y - 0.1e-3, -1.0e-3)
    assert behind[ada.S_V_S] < -1.0e-3


def test_the_surface_velocity_integrates_only_errors_within_its_band() -> None:
    y = 0.00205
    assert _adaptive_step(6.0, y, y, 0.0)[ada.S_V_S] > 0.0  # 4 N under F_d
    assert _adaptive_step(1.0, y, y, 0.0)[ada.S_V_S] == 0.0  # 9 N under: a transient
    assert _adaptive_step(1.0, y, y, 0.0)[ada.S_Y_I] > y  # which the proportional path takes
