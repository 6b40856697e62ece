"""The supervisor's stiffening vent: a surface that stiffens under the pad empties the chamber.

The measured force above the cap (min(limit - guard, F_d + margin)), risen faster than
STIFFENING_RATE_N_PER_S over the last sample, with the piston pushed up: the valve bound drives
the pressure force to nothing at once, until the force is back under the cap. Checked sample by
sample on `observe_contact` and `supervise_valve`, then on the case that showed it (session 10's
probes): x10 over 50 ms at F_d 25 N from 3e4 N/m, where a free mass stays at 38.2 N and the loop
pressed 53.6 / 54.4 N (linear / nonlinear, seed 0) before.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup
from force_control.scenario import parse_scenario
from force_control.situations import (
    LIMIT_N,
    build_cases,
    build_scenario_table,
    free_mass_peak_N,
    stiffness_change_case,
)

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
        (24.0, 26.5, -0.01),  # under the cap, and still by the next sample at 2.5 N a sample
        (27.5, 29.0, -0.01),  # 1500 N/s (5 mm/s on 3e5 N/m): vented once above the cap only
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


def test_a_force_that_passes_the_cap_by_the_next_sample_vents_a_sample_early() -> None:
    # 24 -> 29 N in a sample: under the 30 N cap now, 34 N by the next sample at that rate.
    p, s = _in_contact(24.0, 29.0)
    assert _bound(p, s, 29.0, -0.01) == pytest.approx(_vent(p, -0.01))
    assert s[sup.S_VENTING] == 1.0


def _real_cylinder() -> tuple[np.ndarray, np.ndarray]:
    case = next(c for c in build_cases() if c.name == "x10 at k_e 30000, F_d 25, over 50 ms")
    config = parse_scenario(build_scenario_table(case, "nonlinear", 0), case.name).controller
    p = ForceController(config).parameters[3].copy()
    assert p[sup.P_VENT_FULL] == 1.0
    s = np.zeros(sup.N_STATE)
    sup.reset_supervisor(p, s, 0.0)
    return p, s


def _bounds(p: np.ndarray, s: np.ndarray, forces: tuple[float, ...]) -> list[float]:
    """The bound on a fill of 1 V at each sample, the piston going up at 10 mm/s."""
    bounds = []
    for f in forces:
        sup.observe_contact(p, s, f, Y)
        bounds.append(_bound(p, s, f, -0.01, 5.0))
    return bounds


def test_the_real_cylinder_vents_with_its_full_exhaust_while_the_force_rises() -> None:
    """Its observer's pressure force reads the chamber empty before it is (6 N left 1 ms after
    the vent's first sample at 10^4 -> 10^5 N/m over 50 ms, F_d 25 N): a vent that begins
    under the cap (a sample early) is not rationed on it while the force still rises, for
    VENT_FULL_S; once the force falls, or after that, the vent bound as above."""
    p, s = _real_cylinder()
    # 25 -> 28 N (3000 N/s, 31 N by the next sample), then still rising, then falling.
    bounds = _bounds(p, s, (F_D, F_D, 28.0, 33.0, 32.0))
    assert bounds[2:4] == [-math.inf, -math.inf]
    assert bounds[4] == pytest.approx(_vent(p, -0.01, 5.0))
    assert s[sup.S_VENTING] == 1.0
    # A force that goes on rising gets the full exhaust for VENT_FULL_S, then the vent bound.
    p, s = _real_cylinder()
    n_full = round(sup.VENT_FULL_S / p[sup.P_DT])
    bounds = _bounds(p, s, (F_D, F_D, *(28.0 + 5.0 * i for i in range(n_full + 3))))
    assert bounds[2 : 2 + n_full] == [-math.inf] * n_full
    assert bounds[-1] == pytest.approx(_vent(p, -0.01, 5.0))
    # The linear cylinder's model has no such error: never the full exhaust.
    assert ForceController(ControllerConfig()).parameters[3][sup.P_VENT_FULL] == 0.0


def test_a_jump_already_above_the_cap_gets_no_full_exhaust() -> None:
    """25 -> 40 N in a sample (an instant jump: its peak is over): the vent bound only. The full
    exhaust there emptied the chamber for nothing (x10 at once at 3e4 N/m, F_d 4 N, nonlinear:
    settled 0.14 -> 0.37 s)."""
    p, s = _real_cylinder()
    bounds = _bounds(p, s, (F_D, F_D, 40.0, 45.0))
    assert s[sup.S_VENTING] == 1.0
    assert bounds[2:] == pytest.approx([_vent(p, -0.01, 5.0)] * 2)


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


@pytest.mark.parametrize("plant", ["stated", "nonlinear"])
def test_a_stiffening_that_no_command_keeps_under_the_limit_peaks_near_the_least_one_can(
    plant: str,
) -> None:
    """x10 over 50 ms at F_d 25 N from 10^4 N/m (session 12's probe), seed 0: a free mass vented
    at the ramp's start peaks at 49.5 N, vented one 1 kHz sample later at 51.4 N, so no causal
    command keeps it under the limit. The loop pressed 56.0 / 57.4 N (linear / nonlinear),
    venting once the force was above the cap; it now presses no more than a free mass vented
    three samples after the change starts (55.0 N)."""
    assert free_mass_peak_N(1.0e4, 1.0e5, 0.05, F_D, blind_s=1.0e-3) > LIMIT_N
    # One sample to see it, one for the linear cylinder's vent, one for friction and exhaust.
    least = free_mass_peak_N(1.0e4, 1.0e5, 0.05, F_D, blind_s=3.0e-3)
    table, judge = stiffness_change_case(1.0e4, 1.0e5, F_D, 0.05)
    table["plant"] = {"model": plant}
    table["sensor"]["seed"] = 0
    trace = parse_scenario(table, "x10 at 10^4 N/m").simulate()
    assert float(np.max(trace.f_contact_N)) <= least
    targets = {target.name: target for target in judge(trace)}
    assert "peak [N]" not in targets  # judged as a jump: back under the limit within 50 ms
    assert targets["back under the limit [s]"].met


def test_without_the_full_exhaust_the_real_cylinder_presses_harder(
    switch_supervisor: Callable[[dict[int, float]], None],
) -> None:
    table, _ = stiffness_change_case(1.0e4, 1.0e5, F_D, 0.05)
    table["plant"] = {"model": "nonlinear"}
    table["sensor"]["seed"] = 0
    peak = float(np.max(parse_scenario(table, "full").simulate().f_contact_N))
    switch_supervisor({sup.P_VENT_FULL: 0.0})
    rationed = float(np.max(parse_scenario(table, "rationed").simulate().f_contact_N))
    assert rationed > peak + 0.5  # 55.4 against 54.1 N
