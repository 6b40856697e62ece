"""A pad thrown off a surface that jumped stiffer, and its way back, on the kernels.

On the real cylinder (its valve flow known) a piston going up faster than the reference ever
retreats gets the full exhaust, and the observer's pressure force never falls under the
chamber at the atmosphere; the observer stops at an end stop it predicts the piston through;
out of contact a reference far ahead of the piston restarts from it; after a throw the
reference comes back to the hold no faster than the viscous friction could brake the piston,
and once the piston is back there it searches on at once (the hold is an extrapolation).
Each rule is checked sample by sample; the jumps they are for (3000 -> 3e5 N/m at F_d 10 and
20 N, 1e4 -> 1e6 N/m, both plants, 5 noise seeds: the nonlinear re-contact was 48.6 / 113 /
72.4 N) are in test_situations.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from force_control import (
    ControllerConfig,
    ForceController,
    ForceSensorParams,
    NonlinearPlantParams,
    SupervisorParams,
)
from force_control import _inner_loop as inner
from force_control import _supervisor as sup
from force_control.nonlinear_plant import linearize


def _real_cylinder(**config: Any) -> ForceController:
    """A controller designed on the nonlinear cylinder's linearisation (its flow known)."""
    params = NonlinearPlantParams()
    model = linearize(params, params.operating_position_m, params.operating_pressure_Pa())
    return ForceController(ControllerConfig(model=model, **config))


def _observer(x1: float, x2: float) -> tuple[np.ndarray, np.ndarray]:
    p = ForceController(ControllerConfig()).parameters[4]
    s = np.zeros(inner.N_STATE)
    s[inner.S_X1], s[inner.S_X2], s[inner.S_X3] = x1, x2, 20.0
    return p, s


def test_the_observer_stops_at_a_stop_it_predicts_the_piston_through() -> None:
    # Measured 1 mm below the top stop at -2 m/s: the next sample's prediction is beyond it.
    p, s = _observer(1.0e-3, -2.0)
    inner.observer_predict(p, s, 0.0, 1.0e-3, 0.0)
    assert s[inner.S_X1] == 0.0
    assert s[inner.S_X2] >= 0.0
    # ... and the bottom stop alike.
    stroke = p[inner.P_STROKE]
    p, s = _observer(stroke - 1.0e-3, 2.0)
    inner.observer_predict(p, s, 0.0, stroke - 1.0e-3, 0.0)
    assert s[inner.S_X1] == stroke
    assert s[inner.S_X2] <= 0.0
    # Inside the stroke the prediction is the model's (10 mm/s over a 1 ms sample).
    p, s = _observer(5.0e-3, -0.01)
    inner.observer_predict(p, s, 0.0, 5.0e-3, 0.0)
    assert 0.0 < s[inner.S_X1] < 5.0e-3
    assert s[inner.S_X2] < 0.0


def _thrown() -> tuple[np.ndarray, np.ndarray]:
    """A supervisor whose pad was thrown off (1000 N lost in a sample, the piston going up)."""
    p = ForceController(ControllerConfig()).parameters[3].copy()
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    forces = (10.0, 1000.0, 400.0, 0.0)
    positions = (5.33e-3, 5.33e-3, 3.33e-3, 1.2e-3)
    for f, y in zip(forces, positions, strict=True):
        sup.observe_contact(p, s, f, y)
    s[sup.S_Y_R] = 8.0e-3  # the law's reference was deep in the surface
    return p, s


def test_a_throw_is_told_and_held_where_the_surface_was() -> None:
    p, s = _thrown()
    assert s[sup.S_CONTACT] == 0.0
    assert s[sup.S_THROWN] == 1.0
    assert s[sup.S_LIFTED] == 0.0
    # The last two samples (600 N over 2 mm: 3e5 N/m) put the surface 400 N / 3e5 N/m above
    # the last: held there plus the impact margin at that stiffness.
    k = 600.0 / 2.0e-3
    surface = 3.33e-3 - 400.0 / k
    assert s[sup.S_Y_LAST] == pytest.approx(surface + p[sup.P_MARGIN] / k, rel=1e-9)


def test_a_piston_far_behind_the_reference_restarts_it() -> None:
    p, s = _thrown()
    dt = p[sup.P_DT]
    # The pad at the top stop, 2 mm above the hold, the law asking for 8 mm.
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, 0.0, 10.0, 10.0)
    assert 0.0 < y_r <= p[sup.P_FREE_SPEED] * dt + 1e-15
    # With the rule off (a lead of 1 m) the reference stands at the hold, 2 mm ahead: the
    # position loop drove the piston there at 0.1-0.2 m/s.
    p, s = _thrown()
    p[sup.P_LEAD] = 1.0
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, 0.0, 10.0, 10.0)
    assert y_r >= s[sup.S_Y_LAST] > 1.9e-3
    lead = p[sup.P_LEAD] = ForceController(ControllerConfig()).parameters[3][sup.P_LEAD]
    # A piston within the lead is not pulled back to: the reference deepens from where it is.
    p, s = _thrown()
    s[sup.S_Y_R] = 1.0e-3
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, 1.0e-3 - 0.9 * lead, 10.0, 10.0)
    assert y_r > 1.0e-3


def test_after_a_throw_the_way_back_is_as_fast_as_the_friction_can_brake() -> None:
    p, s = _thrown()
    dt, hold = p[sup.P_DT], s[sup.S_Y_LAST]
    rate = p[sup.P_BRAKE_RATE]  # f / M
    assert rate == pytest.approx(80.0 / 2.4, rel=1e-3)  # Table I: f 80 N s/m, M 2.4 kg
    y = hold - 0.3e-3  # 0.3 mm above the hold: 5 mm/s
    s[sup.S_Y_R] = y
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0)
    assert (y_r - y) / dt == pytest.approx(sup.BRAKE_SHARE * rate * 0.3e-3, rel=1e-6)
    # Far above: at most the free speed; at the hold: the approach speed.
    s[sup.S_Y_R] = 0.0
    assert sup.supervise_reference(p, s, 8.0e-3, 0.0, 0.0, 10.0, 10.0) == pytest.approx(
        p[sup.P_FREE_SPEED] * dt
    )
    y = s[sup.S_Y_R] = hold - 1e-9
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0)
    assert (y_r - y) / dt == pytest.approx(p[sup.P_APPROACH_SPEED], rel=1e-3)
    # Any other loss (not thrown): the approach speed.
    s[sup.S_THROWN], s[sup.S_Y_R] = 0.0, y
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0)
    assert (y_r - y) / dt == pytest.approx(p[sup.P_APPROACH_SPEED], rel=1e-6)


def test_after_a_throw_the_search_starts_once_the_piston_is_back_at_the_hold() -> None:
    p, s = _thrown()
    dt, hold = p[sup.P_DT], s[sup.S_Y_LAST]
    creep = p[sup.P_HOLD_CREEP]
    # Short of the hold (within the lead): the reference stops at the hold (and its creep).
    y = s[sup.S_Y_R] = hold - 0.5 * creep
    for _ in range(200):
        y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0)
        sup.observe_contact(p, s, 0.0, y)
    assert y_r == pytest.approx(hold + creep)
    # Back at the hold, nothing touching, 0.2 s after the loss (the search delay is 10 s): the
    # hold was an extrapolation, the search goes on at the approach speed.
    assert s[sup.S_T_LOST] < 0.05 * p[sup.P_SEARCH_DELAY]
    y = s[sup.S_Y_R] = hold + creep
    y_r = sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0)
    assert (y_r - y) / dt == pytest.approx(p[sup.P_APPROACH_SPEED], rel=1e-6)
    # The search within the hold's time goes no deeper than the setpoint and the margin need
    # on the secant before the throw (a surface that threw the pad and left).
    k = min(max(s[sup.S_K_SECANT], p[sup.P_K_LOW]), p[sup.P_K_HIGH])
    bottom = hold + (10.0 + p[sup.P_MARGIN]) / k
    y = s[sup.S_Y_R] = bottom
    assert sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0) == pytest.approx(bottom)
    # Any other loss (a fade) holds there until the delay is over.
    y = s[sup.S_Y_R] = hold + creep
    s[sup.S_THROWN] = 0.0
    assert sup.supervise_reference(p, s, 8.0e-3, 0.0, y, 10.0, 10.0) == pytest.approx(y)


def test_on_the_real_cylinder_a_piston_thrown_up_gets_the_full_exhaust() -> None:
    controller = _real_cylinder()
    p = controller.parameters[3]
    dt, speed = p[sup.P_DT], p[sup.P_THROW_SPEED]
    assert speed == pytest.approx(0.3)  # throw_speed_m_s, 1.5 x the fastest retreat
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 5.0e-3)
    s[sup.S_CONTACT], s[sup.S_T_LOST] = 1.0, 0.0
    # Up by 1.01 x the threshold in a sample: full exhaust, whatever the law asked.
    y = 5.0e-3 - 1.01 * speed * dt
    assert sup.supervise_valve(p, s, 0.01, 10.0, 0.0, 10.0, 10.0, y) == -np.inf
    # ... and the valve's command clips it to its range, the observer told what that gives.
    pl = controller.parameters[4]
    sl = np.zeros(inner.N_STATE)
    sl[inner.S_X1], sl[inner.S_X3] = y, 10.0
    sent, design = inner.valve_command(pl, sl, -np.inf, y)
    assert sent == -pl[inner.P_U_LIMIT]
    assert np.isfinite(design) and design < 0.0
    # Up at 0.99 x the threshold (the reference's fastest retreat and more): the law's command.
    s[sup.S_Y_PREV] = 5.0e-3
    y = 5.0e-3 - 0.99 * speed * dt
    assert sup.supervise_valve(p, s, 0.01, 10.0, 0.0, 10.0, 10.0, y) == 0.01
    # Out of contact (a reset, an approach) nothing is thrown: 50 ms after a loss and before
    # any contact the law's command stands.
    for lost in (sup.THROW_WINDOW_S, -1.0):
        s[sup.S_CONTACT], s[sup.S_T_LOST], s[sup.S_Y_PREV] = 0.0, lost, 5.0e-3
        assert sup.supervise_valve(p, s, 0.01, 10.0, 0.0, 10.0, 0.0, 4.0e-3) == 0.01
    # The linear model's exhaust would pull the piston (the stated plant): the rule is off.
    p = ForceController(ControllerConfig()).parameters[3]
    assert p[sup.P_THROW_SPEED] == 0.0
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 5.0e-3)
    assert sup.supervise_valve(p, s, 0.01, 10.0, 0.0, 10.0, 10.0, 4.0e-3) == 0.01


def test_the_throw_speed_stays_above_the_retreat_and_the_position_noise() -> None:
    # A fast contact speed (the reference retreats at 4 x 0.2 m/s): 1.5 x that.
    fast = _real_cylinder(supervisor=SupervisorParams(contact_speed_m_s=0.2))
    assert fast.parameters[3][sup.P_THROW_SPEED] == pytest.approx(1.2)
    # 20 um of position noise at 5 kHz: a difference of two readings has 28 um rms per
    # 0.2 ms; 6 of those is 0.85 m/s (with 0.3 m/s the noise fired it 240 times in a hold).
    noisy = _real_cylinder(rate_hz=5000.0, sensor=ForceSensorParams(position_noise_rms_m=20e-6))
    expected = sup.THROW_NOISE_SD * 20e-6 * 5000.0
    assert noisy.parameters[3][sup.P_THROW_SPEED] == pytest.approx(expected)
    assert expected == pytest.approx(0.849, abs=1e-3)


def test_the_observers_pressure_force_never_falls_under_the_atmospheres() -> None:
    pl = _real_cylinder().parameters[4]
    floor = pl[inner.P_F_P_FLOOR]
    assert floor == pytest.approx(-2.4 * 9.81)  # -M g: the axis horizontal at worst
    s = np.zeros(inner.N_STATE)
    s[inner.S_X1], s[inner.S_X3] = 5.0e-3, floor + 0.1
    inner.observer_predict(pl, s, -pl[inner.P_U_LIMIT], 5.0e-3, 0.0)  # full exhaust
    assert s[inner.S_X3] == floor
    # The stated (linear) model has no atmosphere: its pressure force goes on falling.
    pl = ForceController(ControllerConfig()).parameters[4]
    s = np.zeros(inner.N_STATE)
    s[inner.S_X1], s[inner.S_X3] = 5.0e-3, floor + 0.1
    inner.observer_predict(pl, s, -pl[inner.P_U_LIMIT], 5.0e-3, 0.0)
    assert s[inner.S_X3] < floor
