"""The step figures on responses whose figures are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from force_control import compute_step_metrics

T = np.arange(0.0, 10.0, 1e-4)


def test_first_order_rise_time_is_tau_ln9() -> None:
    tau = 0.3
    f = 10.0 + 20.0 * (1.0 - np.exp(-T / tau))
    m = compute_step_metrics(T, f, 0.0, 10.0, 30.0, band_N=0.5)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2e-4)
    assert m.overshoot_percent == 0.0
    assert m.settling_time_s == pytest.approx(tau * math.log(20.0 / 0.5), abs=2e-4)
    assert abs(m.steady_state_error_N) < 1e-6


def test_second_order_overshoot() -> None:
    zeta, wn = 0.4, 10.0
    wd = wn * math.sqrt(1 - zeta**2)
    unit = 1 - np.exp(-zeta * wn * T) * (
        np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T)
    )
    m = compute_step_metrics(T, 5.0 * unit, 0.0, 0.0, 5.0)
    expected = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert m.overshoot_percent == pytest.approx(expected, rel=1e-3)


def test_never_settled_and_downward_steps() -> None:
    f = np.where(T < 5.0, 30.0, 20.0) + np.where(T > 9.0, 3.0, 0.0)
    m = compute_step_metrics(T, f, 5.0, 30.0, 20.0)
    assert math.isinf(m.settling_time_s)
    assert m.rise_time_s == 0.0
    with pytest.raises(ValueError, match="no step"):
        compute_step_metrics(T, f, 5.0, 20.0, 20.0)
