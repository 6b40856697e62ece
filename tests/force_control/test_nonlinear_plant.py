"""The nonlinear cylinder: its flow law, its linearisation, its integrator's convergence."""

from __future__ import annotations

import numpy as np
import pytest

from force_control import NonlinearPlantParams, build_stated_model, integrate_open_loop, linearize
from force_control.exceptions import ScenarioError
from force_control.nonlinear_plant import _mass_flow
from force_control.pneumatic_plant import PneumaticParams

DT_S = 1e-3
K_E = 3000.0
Y0 = 0.015


def _pulse_response(
    params: NonlinearPlantParams, amplitude_V: float
) -> tuple[np.ndarray, np.ndarray]:
    """Piston deviation after a 10 ms valve pulse: nonlinear and linearised."""
    y_e = Y0 - params.operating_force_N / K_E
    pa0 = params.operating_pressure_Pa()
    u = np.zeros(300)
    u[:10] = amplitude_V
    states = integrate_open_loop(
        params, np.array([Y0, 0.0, pa0]), u, DT_S, stiffness_N_per_m=K_E, surface_position_m=y_e
    )
    ad, bd = linearize(params, Y0, pa0).discretize(DT_S, K_E)
    x, linear = np.zeros(3), [0.0]
    for value in u:
        x = ad @ x + bd @ np.array([value, 0.0])
        linear.append(x[0])
    return states[:, 0] - Y0, np.array(linear)


def test_small_signals_agree_with_the_linearised_model() -> None:
    params = NonlinearPlantParams(coulomb_friction_N=0.0)
    errors = []
    for amplitude in (0.01, 0.005):
        nonlinear, linear = _pulse_response(params, amplitude)
        assert np.max(np.abs(nonlinear)) > 1e-4 * amplitude / 0.01  # it moved
        errors.append(np.max(np.abs(nonlinear - linear)) / np.max(np.abs(nonlinear)))
    assert errors[0] < 0.03
    # The mismatch is the nonlinearity: it halves with the amplitude.
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.1)


def test_rest_at_the_operating_point_is_an_equilibrium() -> None:
    params = NonlinearPlantParams()
    y_e = Y0 - params.operating_force_N / K_E
    states = integrate_open_loop(
        params,
        np.array([Y0, 0.0, params.operating_pressure_Pa()]),
        np.zeros(100),
        DT_S,
        stiffness_N_per_m=K_E,
        surface_position_m=y_e,
    )
    np.testing.assert_allclose(states[-1, 0], Y0, atol=1e-12)


def _integrate(u: np.ndarray, y0: float, y_e: float, substeps: int) -> np.ndarray:
    params = NonlinearPlantParams()
    contact = K_E * max(y0 - y_e, 0.0)
    return integrate_open_loop(
        params,
        np.array([y0, 0.0, params.operating_pressure_Pa(contact)]),
        u,
        DT_S,
        stiffness_N_per_m=K_E,
        surface_position_m=y_e,
        substeps=substeps,
    )[:, 0]


def test_rk4_converges_at_fourth_order_on_smooth_motion() -> None:
    # In contact, moderate signals: the right-hand side is smooth along the solution.
    u = np.concatenate([np.full(20, 0.2), np.full(20, -0.1), np.zeros(60)])
    reference = _integrate(u, Y0, Y0 - 10.0 / K_E, 64)
    errors = [np.max(np.abs(_integrate(u, Y0, Y0 - 10.0 / K_E, n) - reference)) for n in (4, 8, 16)]
    assert errors[0] > 0.0
    assert errors[1] / errors[0] < 1 / 8 and errors[2] / errors[1] < 1 / 8
    # The default (20 per ms) is converged far below what a force sensor resolves.
    assert np.max(np.abs(_integrate(u, Y0, Y0 - 10.0 / K_E, 20) - reference)) < 1e-10


def test_rk4_at_the_default_substep_is_converged_in_harsh_motion() -> None:
    # Out of contact, into the end stop: the stop is met at a substep boundary, so the error is
    # first order in the substep there (a few µm at 20 per ms), where no force depends on it.
    u = np.where(np.arange(200) < 50, 0.5, -0.3)
    reference = _integrate(u, 0.005, 0.01, 640)
    errors = [np.max(np.abs(_integrate(u, 0.005, 0.01, n) - reference)) for n in (5, 20, 160)]
    assert errors[2] < errors[1] < errors[0]
    assert errors[1] < 5e-6


def test_flow_is_continuous_at_the_critical_pressure_ratio() -> None:
    c = NonlinearPlantParams().build_vector()
    critical = c[16]
    upstream = 4e5
    below = _mass_flow(c, 1e-6, upstream, upstream * critical * (1 - 1e-9))
    above = _mass_flow(c, 1e-6, upstream, upstream * critical * (1 + 1e-9))
    assert above == pytest.approx(below, rel=1e-6)
    assert _mass_flow(c, 1e-6, upstream, upstream) == 0.0


def test_default_spool_gain_reproduces_the_stated_gain() -> None:
    params = NonlinearPlantParams()
    lin = linearize(params, params.operating_position_m, params.operating_pressure_Pa())
    assert lin.force_rate_gain_N_per_V_s == pytest.approx(
        build_stated_model().force_rate_gain_N_per_V_s, rel=1e-9
    )
    # Its pneumatic stiffness is of the stated model's order (1.9 kN/m vs 5 kN/m).
    assert 1000.0 < lin.stiffness_N_per_m < 5000.0


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (
            lambda: NonlinearPlantParams(coulomb_velocity_m_s=0.0),
            r"NonlinearPlantParams\.coulomb_velocity_m_s = 0\.0: must be a number in \(0, 1\]",
        ),
        (
            lambda: NonlinearPlantParams(valve_limit_V=1e3 + 1.0),
            r"NonlinearPlantParams\.valve_limit_V = 1001\.0: must be a number in \(0, 1000\] \[V\]",
        ),
        (
            lambda: NonlinearPlantParams(pneumatic=PneumaticParams(stroke_m=-0.01)),
            r"PneumaticParams\.stroke_m = -0\.01: must be a number in \(0, inf\) \[m\]",
        ),
        (
            lambda: NonlinearPlantParams(operating_position_m=0.031),
            r"nonlinear\.operating_position_m = 0\.031: must be in \[0, 0\.03\] \[m\]",
        ),
    ],
)
def test_parameters_built_in_code_are_checked(make: object, pattern: str) -> None:
    with pytest.raises(ScenarioError, match=pattern):
        make()  # type: ignore[operator]


def test_valve_compensation_gives_the_design_gain_both_ways() -> None:
    """The controller's valve command, through the plant's real valve, gives g U both ways."""
    from force_control._inner_loop import (
        MAX_VALVE_FACTOR,
        N_STATE,
        S_X3,
        build_inner_loop_parameters,
        valve_command,
    )

    plant = NonlinearPlantParams()
    design = linearize(plant, plant.operating_position_m, plant.operating_pressure_Pa())
    assert design.valve_flow is not None
    kwargs = {
        "mass_kg": design.mass_kg,
        "damping_N_s_per_m": design.damping_N_s_per_m,
        "stiffness_N_per_m": design.stiffness_N_per_m,
        "force_rate_gain_N_per_V_s": design.force_rate_gain_N_per_V_s,
        "pole_rad_s": 200.0,
        "design_stiffness_N_per_m": 5e4,
        "valve_limit_V": 10.0,
        "observer_a": np.eye(4),
        "observer_b": np.zeros(4),
        "observer_gain": np.zeros((4, 2)),
        "stroke_m": 0.03,
    }
    p = build_inner_loop_parameters(**kwargs, valve_flow=design.valve_flow)
    c = plant.build_vector()
    y = plant.operating_position_m
    volume = plant.dead_volume_m3 + plant.pneumatic.piston_area_m2 * y
    chamber_gain = plant.pneumatic.piston_area_m2 * 1.4 * 287.1 * 290.0 / volume  # dF_p/dm
    for force in (2.0, 10.0, 30.0):
        s = np.zeros(N_STATE)
        s[S_X3] = force
        pa = plant.operating_pressure_Pa(force)
        for u in (0.05, -0.05):
            sent, effective = valve_command(p, s, u, y)
            area = c[14] * abs(sent)
            q = _mass_flow(c, area, c[7], pa) if sent > 0 else -_mass_flow(c, area, pa, c[8])
            # F_p' of the real valve (at rest) equals the design's g times the effective command.
            assert chamber_gain * q == pytest.approx(
                design.force_rate_gain_N_per_V_s * effective, rel=0.02
            )
            assert effective == pytest.approx(u)  # within the factor's bound here
    # Without a flow characteristic the command passes unchanged.
    plain = build_inner_loop_parameters(**kwargs)
    assert valve_command(plain, np.zeros(N_STATE), -0.05, y) == (-0.05, -0.05)
    # Near the atmosphere the exhaust fades: the factor stops at its bound.
    sent, effective = valve_command(p, np.zeros(N_STATE), -0.05, y)
    assert sent == pytest.approx(-0.05 * MAX_VALVE_FACTOR)
    assert effective == pytest.approx(-0.05)
