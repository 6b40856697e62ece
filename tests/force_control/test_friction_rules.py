"""The inner loop's friction feedforward, on the kernel and on the case it is for.

`_inner_loop.friction_feedforward` gives the pressure force the change of the model's Coulomb
friction in the direction the reference moves; the observer is predicted without it.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _inner_loop as inner
from force_control.nonlinear_plant import NonlinearPlantParams, linearize
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table


def _friction_loop() -> tuple[np.ndarray, float, float]:
    """The inner loop's parameters on the nonlinear cylinder's design (1 N of friction), its
    force rate gain g [N/(V s)] and sample [s]."""
    plant = NonlinearPlantParams()
    design = linearize(plant, plant.operating_position_m, plant.operating_pressure_Pa())
    config = ControllerConfig(model=design)
    pl = ForceController(config).parameters[4]
    return pl, design.force_rate_gain_N_per_V_s, config.dt_s


def _pressure_change_N(
    pl: np.ndarray, s: np.ndarray, y_r: np.ndarray, g: float, dt: float, contact: bool = True
) -> float:
    """The pressure force [N] the feedforward's volts add over the references y_r [m]."""
    return sum(inner.friction_feedforward(pl, s, y, contact) for y in y_r) * g * dt


def test_the_friction_is_fed_forward_in_the_reference_direction() -> None:
    pl, g, dt = _friction_loop()
    assert pl[inner.P_FRICTION] == pytest.approx(1.0)
    s = np.zeros(inner.N_STATE)
    inner.reset_inner_loop(s, 0.002)
    speed = 2.0e-3  # [m/s]
    t = np.arange(1, 51) * dt
    down = 0.002 + speed * t
    assert _pressure_change_N(pl, s, down, g, dt) == pytest.approx(1.0)  # + F_c
    up = down[-1] - speed * t
    assert _pressure_change_N(pl, s, up, g, dt) == pytest.approx(-2.0)  # the reversal: -2 F_c
    assert _pressure_change_N(pl, s, np.full(50, up[-1]), g, dt) == pytest.approx(1.0)  # at rest


def test_a_reference_dithering_within_the_deadband_gets_no_feedforward() -> None:
    pl = _friction_loop()[0]
    s = np.zeros(inner.N_STATE)
    inner.reset_inner_loop(s, 0.002)
    rng = np.random.default_rng(0)
    y_r = 0.002 + 0.02e-6 * rng.standard_normal(2000)  # 0.02 um rms: a hold's reference noise
    volts = [inner.friction_feedforward(pl, s, y, True) for y in y_r]
    assert max(abs(v) for v in volts) == 0.0


def test_out_of_contact_nothing_is_fed_forward_and_a_contact_starts_at_rest() -> None:
    pl, g, dt = _friction_loop()
    s = np.zeros(inner.N_STATE)
    inner.reset_inner_loop(s, 0.0)
    approach = 3.0e-3 * np.arange(1, 101) * dt  # the approach at 3 mm/s
    assert _pressure_change_N(pl, s, approach, g, dt, contact=False) == 0.0
    # The impact: the reference jumps back to the piston, 40 um, in one sample, then holds:
    # one kick against the jump, gone once the low-pass has let it pass.
    impact = np.full(30, approach[-1] - 40e-6)
    assert _pressure_change_N(pl, s, impact, g, dt) == pytest.approx(0.0, abs=1e-12)
    assert s[inner.S_F_FRICTION] == 0.0


def test_at_the_contacts_end_the_observer_holds_what_the_chamber_holds() -> None:
    """The observer is predicted without the feedforward's volts, so its pressure force is
    net of the friction fed forward. At the contact's end all of it is taken back in that
    sample: the volts sent over the contact sum to 0, so the chamber holds what the observer
    (and the lift-off vent it sets) believes, whichever way the reference moved. What is
    left is the friction the observer never models while the piston still moves, as in any
    free motion without the feedforward."""
    pl, g, dt = _friction_loop()
    for speed in (2.0e-3, -2.0e-3):  # [m/s]: the reference pressing, retreating
        s = np.zeros(inner.N_STATE)
        inner.reset_inner_loop(s, 0.002)
        y_r = 0.002 + speed * np.arange(1, 101) * dt
        volts = [inner.friction_feedforward(pl, s, y, True) for y in y_r]
        assert sum(volts) * g * dt == pytest.approx(np.sign(speed))  # in contact: all of F_c
        end = inner.friction_feedforward(pl, s, y_r[-1] + speed * dt, False)
        assert (sum(volts) + end) * g * dt == pytest.approx(0.0, abs=1e-12)
        assert s[inner.S_F_FRICTION] == 0.0


def test_without_friction_in_the_model_nothing_is_fed_forward() -> None:
    pl = ForceController(ControllerConfig()).parameters[4]
    s = np.zeros(inner.N_STATE)
    inner.reset_inner_loop(s, 0.002)
    assert all(inner.friction_feedforward(pl, s, 0.002 + 2e-6 * k, True) == 0.0 for k in range(50))


def test_the_sine_moving_surface_keeps_contact_on_the_nonlinear_cylinder() -> None:
    """Sine 0.3 mm at 1 Hz on 3e4 N/m at F_d 3 N, seed 4: without the feedforward the piston
    hunted across the reversals and lost the surface (4.40 N of error, F = 0 for a second)."""
    name = "sine 0.3 mm 1 Hz, k_e 30000, F_d 3"
    case = next(c for c in build_cases() if c.name == name)
    trace = parse_scenario(build_scenario_table(case, "nonlinear", 4), name).simulate()
    error = next(t for t in case.judge(trace) if t.name.startswith("max abs error"))
    assert error.value < 2.5
