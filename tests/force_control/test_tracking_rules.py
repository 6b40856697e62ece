"""The adaptive law's anti-windup and the band of its surface-velocity state, on the kernel.

Checked sample by sample on `adaptive_step` itself; the situations they are for (a 10x
stiffening, a 10x drop, re-contact, a surface approaching at 5 mm/s) are in
test_situations.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _adaptive_law as ada


def _adaptive_step(
    f: float,
    y: float,
    base: float,
    v_s: float,
    *,
    capped: bool = False,
    y_previous: float | None = None,
    f_previous: float | None = None,
    f_d_before: float = 10.0,
    measured: bool = True,
    k_s: float = 3.0e4,
    k_tracked: float = 0.0,
) -> np.ndarray:
    """One contact sample at F_d = 10 N (f_d_before the sample before), secant k_s [N/m]
    (`measured`: in this contact, else the supervisor's default), the stiffness tracker's mean
    k_tracked [N/m] (0: none, the secant alone); the piston was at y_previous
    [m] and the force f_previous [N]. By default the surface measured over the sample moves at
    v_s (the piston v_s dt back, the force as now), so that the pull towards it adds nothing."""
    controller = ForceController(ControllerConfig())
    pa, pi = controller.parameters[2], controller.parameters[1]
    sa, si = np.zeros(ada.N_STATE), np.zeros(controller.state[1].size)
    ada.reset_adaptive(sa, 3.0e4, 0.002)
    sa[ada.S_Y_I], sa[ada.S_V_S], sa[ada.S_F_PREVIOUS] = base, v_s, f_d_before
    dt = controller.parameters[2][ada.P_DT]
    sa[ada.S_Y_PREVIOUS] = y - v_s * dt if y_previous is None else y_previous
    sa[ada.S_F_MEASURED_PREVIOUS] = f if f_previous is None else f_previous
    sa[ada.S_V_MEASURED] = v_s
    ada.adaptive_step(
        pa, sa, pi, si, 10.0, 10.0, f, y, True, False, base, k_s, capped, measured, k_tracked
    )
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


def test_the_surface_velocity_holds_behind_a_moving_setpoint() -> None:
    # The setpoint's change is fed forward; the error it leaves while the force follows a
    # shaped setpoint is the loop's lag, not a moving surface: integrated, it wound v_s to its
    # bound after a contact and the force overshot (2000 N/m at 10 N: 5.9 % noise-free).
    y = 0.00205
    rising = 10.0 - 0.01  # 10 N/s at 1 kHz
    assert _adaptive_step(8.0, y, y, 0.0, f_d_before=rising)[ada.S_V_S] == 0.0  # behind it
    assert _adaptive_step(11.0, y, y, 0.0, f_d_before=rising)[ada.S_V_S] < 0.0  # ahead: brake
    assert _adaptive_step(8.0, y, y, 0.0, f_d_before=10.0)[ada.S_V_S] > 0.0  # it stands
    assert _adaptive_step(8.0, y, y, 0.0, f_d_before=10.0 - 1e-4)[ada.S_V_S] > 0.0  # 0.1 N/s


def test_at_the_force_cap_a_piston_carried_back_gives_the_surface_velocity() -> None:
    y, dt = 0.00205, 1.0e-3  # the default controller's sample [s]
    back = y + 5.0e-3 * dt  # the piston retreated 5 um over the last sample: 5 mm/s
    # Pressing 5 N too hard with the base ahead of the piston, the valve at the cap: the
    # surface carries the piston; v_s takes its velocity (the base is back at the piston).
    carried = _adaptive_step(15.0, y, y + 0.2e-3, 0.0, capped=True, y_previous=back)
    np.testing.assert_allclose(carried[ada.S_V_S], -5.0e-3, rtol=1e-9)
    # The base restarts at the piston and retreats by v_s dt plus w_i dt 5 N / k_s (5 + 5 um).
    assert y - 10.2e-6 < carried[ada.S_Y_I] < y - 9.8e-6
    # The same sample with the valve free: v_s holds (the stiffening rule alone).
    free = _adaptive_step(15.0, y, y + 0.2e-3, 0.0, capped=False, y_previous=back)
    assert free[ada.S_V_S] == 0.0
    # Thrown back at 26 mm/s (a stiffening, faster than a surface moves): v_s holds.
    thrown = y + 26.0e-3 * dt
    held = _adaptive_step(15.0, y, y + 0.2e-3, -1.0e-3, capped=True, y_previous=thrown)
    assert held[ada.S_V_S] == -1.0e-3
    # A piston going deeper at the cap says nothing about an approaching surface: v_s = 0.
    deeper = _adaptive_step(15.0, y, y + 0.2e-3, -1.0e-3, capped=True, y_previous=y - 5.0e-6)
    assert deeper[ada.S_V_S] == 0.0


def test_a_brake_on_a_moving_setpoint_winds_at_most_its_bound() -> None:
    # An error ahead of a rising setpoint brakes (v_s < 0), to at most BRAKE_N_PER_S / k_s: a
    # re-contact after a 10x stiffening threw the piston off wound 28-30 N/s on the shaped
    # setpoint, which then held the force 1-1.5 N under it for 0.3 s.
    y, k_s = 0.00205, 3.0e4
    rising = 10.0 - 0.01  # 10 N/s at 1 kHz
    bound = ada.BRAKE_N_PER_S / k_s
    near = _adaptive_step(15.0, y, y, -0.99 * bound, f_d_before=rising)
    np.testing.assert_allclose(near[ada.S_V_S], -bound, rtol=1e-12)  # stops at the bound
    beyond = _adaptive_step(15.0, y, y, -1.5 * bound, f_d_before=rising)
    assert beyond[ada.S_V_S] == -1.5 * bound  # a v_s from elsewhere: held, not wound further
    # The setpoint stands: the same error is a surface that moves, v_s integrates past it.
    assert _adaptive_step(15.0, y, y, -0.99 * bound)[ada.S_V_S] < -1.01 * bound


def test_the_surface_velocity_waits_for_the_secant_of_the_present_contact() -> None:
    # Before the secant is measured in this contact, k_s is the supervisor's default (3000 N/m,
    # up to 100x soft): the error over it winds v_s that much too far (a re-contact on 3e5 N/m
    # after a 10x stiffening: -0.05 mm/s in 3 samples, the force 0.7-0.9 N short for 0.25 s).
    y = 0.00205
    assert _adaptive_step(8.0, y, y, -1.0e-4, measured=False)[ada.S_V_S] == -1.0e-4  # holds
    assert _adaptive_step(8.0, y, y, -1.0e-4, measured=True)[ada.S_V_S] > -1.0e-4  # integrates


def test_the_surface_velocity_integrates_an_error_beyond_the_noise_more() -> None:
    # Within VELOCITY_QUIET_N (a hold's noise) v_s integrates the error once; beyond it, the
    # excess 1 + VELOCITY_EXCESS_GAIN times (a surface moving under the pad holds it there).
    y = 0.00205
    quiet = ada.VELOCITY_QUIET_N
    small = _adaptive_step(10.0 - quiet, y, y, 0.0)[ada.S_V_S]
    large = _adaptive_step(10.0 - 2.0 * quiet, y, y, 0.0)[ada.S_V_S]
    assert small > 0.0
    np.testing.assert_allclose(large, (2.0 + ada.VELOCITY_EXCESS_GAIN) * small)


def test_the_surface_velocity_is_pulled_towards_the_measured_one() -> None:
    # y' - F' / k_s, filtered, is the surface's velocity: v_s moves towards it at
    # SURFACE_PULL_RAD_S, so the force error does not have to integrate its way through each
    # change of the surface's speed (a 0.3 mm, 1 Hz wave at 3e4 N/m, nonlinear, F_d 10: 1.27 N
    # off F_d without the pull).
    y, dt, k_s = 0.00205, 1.0e-3, 3.0e4
    step = 2.0e-6  # the piston went 2 um deeper over the sample
    # At F_d, the force as before: the surface receded with the piston at 2 mm/s.
    receding = _adaptive_step(10.0, y, y, 0.0, y_previous=y - step, f_previous=10.0)
    measured = ada.MEASURED_VELOCITY_RAD_S * step
    np.testing.assert_allclose(receding[ada.S_V_MEASURED], measured, rtol=1e-9)
    np.testing.assert_allclose(
        receding[ada.S_V_S], dt * ada.SURFACE_PULL_RAD_S * measured, rtol=1e-9
    )
    # The piston went as deep, the force rose by k_s times that: the surface stood still.
    loaded = _adaptive_step(10.0, y, y, 0.0, y_previous=y - step, f_previous=10.0 - k_s * step)
    assert abs(loaded[ada.S_V_MEASURED]) < 1e-12
    assert abs(loaded[ada.S_V_S]) < 1e-12
    # Before the secant is measured in this contact, nothing is pulled (k_s may be 100x soft).
    early = _adaptive_step(10.0, y, y, 0.0, y_previous=y - step, f_previous=10.0, measured=False)
    assert early[ada.S_V_S] == 0.0
    # Nor is the velocity measured over that default stiffness: an impact read over 3000 N/m on
    # 1e5 N/m was a +4.4 mm/s receding surface, pulled into v_s a sample later (a re-contact
    # after a lift-off at 1e5 N/m, nonlinear: 13.41 N against 12.76 N without the pull).
    assert early[ada.S_V_MEASURED] == 0.0


def test_the_measured_surface_velocity_is_bounded_as_v_s_is() -> None:
    # A stiffening read over the old stiffness is a surface racing up (-368 mm/s at x10 from
    # 3000 N/m): the measured velocity is kept within v_s's own bound.
    y = 0.00205
    jump = _adaptive_step(10.0, y, y, 0.0, y_previous=y - 1.0e-3, f_previous=10.0)
    controller = ForceController(ControllerConfig())
    v_max = controller.parameters[2][ada.P_V_MAX]
    assert v_max < ada.MEASURED_VELOCITY_RAD_S * 1.0e-3  # unbounded, it would be past it
    assert jump[ada.S_V_MEASURED] == pytest.approx(v_max, rel=1e-12)


def test_the_measured_velocity_takes_the_stiffer_of_the_secant_and_the_tracker() -> None:
    # A surface receding under the pad makes the secant read soft (1.02e4 N/m on 3e4 N/m at
    # 5 mm/s): F' / k_s, 3x too big, turned the measured velocity around and a surface
    # receding at 5 mm/s on 3e4 N/m (linear) was 2.22 N off F_d (1.84 N without the pull).
    # The tracker, which learns k from the piston's own motion, read 2.9e4 N/m there; on a
    # wave it read soft (1.5e4 N/m) where the secant was right: the stiffer of the two.
    y, k_e = 0.00205, 3.0e4
    step, receded = 2.0e-6, 1.0e-6  # the piston 2 um deeper, the surface 1 um
    before = 10.0 - k_e * (step - receded)
    measured = ada.MEASURED_VELOCITY_RAD_S * receded
    for k_s, k_tracked in ((k_e / 3.0, k_e), (k_e, k_e / 2.0)):
        state = _adaptive_step(
            10.0, y, y, 0.0, y_previous=y - step, f_previous=before, k_s=k_s, k_tracked=k_tracked
        )
        np.testing.assert_allclose(state[ada.S_V_MEASURED], measured, rtol=1e-9)
    # On the soft secant alone, the surface would be read as coming up.
    alone = _adaptive_step(10.0, y, y, 0.0, y_previous=y - step, f_previous=before, k_s=k_e / 3.0)
    assert alone[ada.S_V_MEASURED] < 0.0


def test_the_measured_surface_velocity_decays_without_motion() -> None:
    # A still piston under a steady force: the measured velocity decays at its bandwidth, and
    # v_s, above it, is pulled down towards it.
    y, dt = 0.00205, 1.0e-3
    controller = ForceController(ControllerConfig())
    pa, pi = controller.parameters[2], controller.parameters[1]
    sa, si = np.zeros(ada.N_STATE), np.zeros(controller.state[1].size)
    ada.reset_adaptive(sa, 3.0e4, 0.002)
    sa[ada.S_Y_I], sa[ada.S_F_PREVIOUS], sa[ada.S_Y_PREVIOUS] = y, 10.0, y
    sa[ada.S_F_MEASURED_PREVIOUS], sa[ada.S_V_MEASURED] = 10.0, 1.0e-3
    ada.adaptive_step(pa, sa, pi, si, 10.0, 10.0, 10.0, y, True, False, y, 3.0e4, False, True, -1.0)
    v_measured = 1.0e-3 * (1.0 - ada.MEASURED_VELOCITY_RAD_S * dt)
    np.testing.assert_allclose(sa[ada.S_V_MEASURED], v_measured, rtol=1e-12)
    np.testing.assert_allclose(sa[ada.S_V_S], dt * ada.SURFACE_PULL_RAD_S * v_measured, rtol=1e-9)


def test_the_pull_waits_for_a_standing_setpoint_and_a_small_error() -> None:
    # In a loading (the setpoint shaped up) or a stiffness change (an error beyond PULL_BAND_N)
    # F' / k_s is not the surface's motion: v_s is not pulled; the force error integrates alone.
    y, step = 0.00205, 2.0e-6

    def v_s(f: float, moved: bool, f_d_before: float = 10.0) -> float:
        """v_s after one sample, the piston 2 um deeper than before (moved) or still."""
        before = y - step if moved else y
        state = _adaptive_step(f, y, y, 0.0, y_previous=before, f_d_before=f_d_before)
        return float(state[ada.S_V_S])

    far = 10.0 - 1.5 * ada.PULL_BAND_N
    assert v_s(far, moved=True) > 0.0  # the error integrates
    assert v_s(far, moved=True) == v_s(far, moved=False)  # and nothing more
    rising = 10.0 - 0.01  # 10 N/s at 1 kHz
    assert v_s(10.5, True, rising) == v_s(10.5, False, rising)  # a brake, not pulled
    # The same error within the band, the setpoint standing: the pull adds to it.
    near = 10.0 - 0.5 * ada.PULL_BAND_N
    assert v_s(near, moved=True) > v_s(near, moved=False)
