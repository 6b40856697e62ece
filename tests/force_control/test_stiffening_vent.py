"""The supervisor's stiffening vent: a surface that stiffens under the pad empties the chamber.

The measured force above the cap (min(limit - guard, F_d + margin)), risen faster than
STIFFENING_RATE_N_PER_S over the last sample, with the piston pushed up: the valve bound drives
the pressure force to nothing at once, until the force is back under the cap. Checked sample by
sample on `observe_contact` and `supervise_valve`, then on the case that showed it (session 10's
probes): x10 over 50 ms at F_d 25 N from 3e4 N/m, where a free mass stays at 38.2 N and the loop
pressed 53.6 / 54.4 N (linear / nonlinear, seed 0) before.
"""

from __future__ import annotations

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import LIMIT_N, build_cases, build_scenario_table, free_mass_peak_N

Y = 0.004  # the piston [m]
F_D = 25.0  # the setpoint [N]: the cap is 30 N


def _in_contact(f_before: float, f_now: float) -> tuple[np.ndarray, np.ndarray]:
    p = ForceController(ControllerConfig()).parameters[3].copy()
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    for f in (F_D, F_D, f_before, f_now):
        sup.observe_contact(p, s, f, Y)
    assert s[sup.S_CONTACT] == 1.0
    return p, s


def _bound(p: np.ndarray, s: np.ndarray, f: float, v_hat: float, f_p: float = F_D) -> float:
    """The bound on a command of 1 V (the law asks to fill)."""
    return sup.supervise_valve(p, s, 1.0, F_D, v_hat, f_p, f, Y)


def _vent(p: np.ndarray, v_hat: float, f_p: float = F_D) -> float:
    return (p[sup.P_CHAMBER] * v_hat - p[sup.P_VENT_RATE] * f_p) / p[sup.P_GAIN]


def test_a_force_rising_fast_through_the_cap_with_the_piston_pushed_up_vents() -> None:
    # 31 -> 36 N in a sample (5000 N/s), the piston going up at 10 mm/s.
    p, s = _in_contact(31.0, 36.0)
    assert _bound(p, s, 36.0, -0.01) == pytest.approx(_vent(p, -0.01))
    assert s[sup.S_VENTING] == 1.0
    # ... it holds while the force stays above the cap, however it moves ...
    sup.observe_contact(p, s, 35.0, Y)
    assert _bound(p, s, 35.0, -0.05, 5.0) == pytest.approx(_vent(p, -0.05, 5.0))
    # ... and ends once the force is under the cap.
    sup.observe_contact(p, s, 29.0, Y)
    assert _bound(p, s, 29.0, -0.05, 0.0) > 0.0
    assert s[sup.S_VENTING] == 0.0


@pytest.mark.parametrize(
    ("f_before", "f_now", "v_hat"),
    [
        (31.0, 31.1, -0.005),  # 100 N/s: a surface approaching (5 mm/s on 2e4 N/m)
        (31.0, 36.0, 0.01),  # the piston still going deeper: an impact
        (24.0, 29.0, -0.01),  # under the cap
    ],
)
def test_no_vent_for_a_slow_rise_an_impact_or_under_the_cap(
    f_before: float, f_now: float, v_hat: float
) -> None:
    p, s = _in_contact(f_before, f_now)
    bound = _bound(p, s, f_now, v_hat)
    assert s[sup.S_VENTING] == 0.0
    expected = (p[sup.P_CHAMBER] * v_hat + p[sup.P_LAMBDA] * (30.0 - F_D)) / p[sup.P_GAIN]
    assert bound == pytest.approx(expected)


def test_a_first_impact_that_loads_is_not_vented() -> None:
    p, s = _in_contact(31.0, 36.0)
    s[sup.S_LOADING] = 1.0
    _bound(p, s, 36.0, -0.01)
    assert s[sup.S_VENTING] == 0.0


@pytest.mark.parametrize("plant", ["stated", "nonlinear"])
def test_a_stiffening_at_25_n_stays_under_the_limit(plant: str) -> None:
    """x10 over 50 ms at F_d 25 N from 3e4 N/m, seed 0: avoidable (a free mass peaks 38.2 N)."""
    assert free_mass_peak_N(3.0e4, 3.0e5, 0.05, F_D) < LIMIT_N
    case = next(c for c in build_cases() if c.name == "x10 at k_e 30000, F_d 25, over 50 ms")
    trace = parse_scenario(build_scenario_table(case, plant, 0), case.name).simulate()
    assert float(np.max(trace.f_contact_N)) < LIMIT_N
