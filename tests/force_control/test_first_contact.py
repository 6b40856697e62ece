"""First contact and sensor lag: the impact, the approach secant and the loop's detuning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController, ForceSensorParams, build_stated_model
from force_control import _adaptive_law as ada
from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import build_cases, build_scenario_table

DEFAULT_APPROACH_M_S = 0.5 * 5.0 / math.sqrt(3.0e5 * 2.4)  # 5 N margin, k_max, Table I's M


def _case(situation: str, name: str, plant: str = "stated", noise_N: float = 0.0) -> dict:
    case = next(c for c in build_cases() if c.situation == situation and c.name == name)
    table = build_scenario_table(case, plant, 0)
    table["sensor"]["noise_rms_N"] = noise_N
    return table


@pytest.mark.parametrize("k_e", [500.0, 3000.0, 3.0e4, 3.0e5])
def test_a_small_setpoint_is_met_without_the_impact_overshooting_it(k_e: float) -> None:
    # F_d = 2 N: the approach at the 5 N margin's speed peaked at 6.6 N on 3e5 N/m (228 %).
    table = _case("hold", f"k_e {k_e:g}, F_d 2, k0 {k_e:g}")
    trace = parse_scenario(table, "<hold>").simulate()
    f, t = trace.f_contact_N, trace.t_s
    first = np.flatnonzero(f > 0.0)[0]
    speed = (trace.y_piston_m[first] - trace.y_piston_m[first - 1]) / (t[1] - t[0])
    assert speed <= 2.0 / 5.0 * DEFAULT_APPROACH_M_S * 1.05  # scaled by F_d / margin
    assert np.max(f) <= 2.0 * 1.05
    settled = np.flatnonzero(np.abs(f - 2.0) > 0.5)
    assert t[settled[-1]] - t[first] < 1.0


def test_the_first_secant_is_measured_on_the_approach() -> None:
    # It was the 3000 N/m default at every onset: 100x the loop gain on 3e5 N/m.
    for k_e in (3.0e4, 3.0e5):
        config = ControllerConfig(sensor=ForceSensorParams())
        controller = ForceController(config)
        plant = build_stated_model()
        ad, bd = plant.discretize(config.dt_s, k_e)
        ad0, bd0 = plant.discretize(config.dt_s, 0.0)
        x = np.zeros(3)
        onset_secant = None
        for _ in range(3000):
            contact = x[0] > 0.002
            u = controller.step(k_e * (x[0] - 0.002) if contact else 0.0, x[0], 10.0)
            supervisor = controller.state[3]
            if supervisor[sup.S_CONTACT] > 0.5:
                onset_secant = supervisor[sup.S_K_SECANT]
                break
            x = (ad @ x + bd @ [u, k_e * 0.002]) if contact else (ad0 @ x + bd0 @ [u, 0.0])
        assert onset_secant is not None
        assert 0.8 * k_e <= onset_secant <= 1.5 * k_e, (k_e, onset_secant)


def test_the_sensor_lag_and_the_detuning_it_asks_for() -> None:
    assert ForceSensorParams().compute_lag_s(1000.0) == 0.0
    assert ForceSensorParams(cutoff_hz=20.0).compute_lag_s(1000.0) == pytest.approx(
        1.0 / (2.0 * math.pi * 20.0)
    )
    assert ForceSensorParams(sample_rate_hz=200.0).compute_lag_s(1000.0) == pytest.approx(2e-3)
    plain = ControllerConfig().build_parameters()[2]
    lagged = ControllerConfig(sensor=ForceSensorParams(sample_rate_hz=200.0)).build_parameters()[2]
    assert lagged[ada.P_INTEGRAL_W] == pytest.approx(plain[ada.P_INTEGRAL_W] / (1.0 + 2.0 / 2.5))
    assert lagged[ada.P_K_REF] == pytest.approx(plain[ada.P_K_REF] / (1.0 + 2.0 / 2.5))


@pytest.mark.parametrize(
    ("sensor", "plant", "overshoot"),
    [
        ("cutoff_hz 20", "stated", 0.05),
        ("sample_rate_hz 200", "stated", 0.055),  # 5.07 % (README)
        ("cutoff_hz 20", "nonlinear", 0.075),  # 7.0 %: friction (README)
        ("sample_rate_hz 200", "nonlinear", 0.11),  # 10.3 %
    ],
)
def test_a_lagging_sensor_on_the_stiffest_surface_settles(
    sensor: str, plant: str, overshoot: float
) -> None:
    # Noise-free. Undetuned, the 20 Hz low-pass made a 3 Hz limit cycle of 0.5-16 N at 3e5 N/m,
    # 200 Hz sampling never settled either (40 % overshoot, with noise).
    table = _case("sensor", f"{sensor}, k_e 300000", plant)
    trace = parse_scenario(table, "<sensor>").simulate()
    f, t = trace.f_contact_N, trace.t_s
    first = t[np.flatnonzero(f > 0.0)[0]]
    outside = np.flatnonzero(np.abs(f - 10.0) > 0.5)
    assert t[outside[-1]] - first < 1.0
    assert np.max(f) <= 10.0 * (1.0 + overshoot)
