"""The position loop's observer gain: Ackermann's formula against scipy's pole placement."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.signal import place_poles

from force_control.force_controller import place_observer_poles
from force_control.pneumatic_plant import build_stated_model


def _plant(rate_hz: float) -> np.ndarray:
    model = build_stated_model()
    m, f, c = model.mass_kg, model.damping_N_s_per_m, model.stiffness_N_per_m
    ao = np.array([[0.0, 1.0, 0.0], [0.0, -f / m, 1.0 / m], [0.0, -c, -model.leak_rate_1_per_s]])
    return expm(ao / rate_hz)


@pytest.mark.parametrize("rate_hz", [200.0, 1000.0, 10000.0, 50000.0])
@pytest.mark.parametrize("pole_rad_s", [50.0, 200.0, 800.0])
def test_gain_equals_scipys_and_places_the_poles(rate_hz: float, pole_rad_s: float) -> None:
    ad = _plant(rate_hz)
    poles = np.exp(-pole_rad_s / rate_hz * np.array([1.0, 1.1, 1.2]))
    gain = place_observer_poles(ad, poles)
    reference = place_poles(ad.T, np.array([[1.0], [0.0], [0.0]]), poles).gain_matrix.T[:, 0]
    np.testing.assert_allclose(gain, reference, rtol=1e-7)
    placed = np.linalg.eigvals(ad - np.outer(gain, [1.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.sort(placed.real), np.sort(poles), atol=1e-10)
    np.testing.assert_allclose(placed.imag, 0.0, atol=1e-7)


def test_an_unobservable_pair_is_refused() -> None:
    ad = np.diag([0.9, 0.8, 0.7])  # the first state's measurement sees neither of the others
    with pytest.raises(ValueError, match="not observable"):
        place_observer_poles(ad, np.array([0.5, 0.6, 0.7]))
