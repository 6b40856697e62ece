"""The linear plant: Table I vs the stated model, exact discretisation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete

from force_control import (
    STATED_MODEL_COEFFICIENTS,
    LinearPlant,
    ScenarioError,
    build_stated_model,
    build_table_model,
    compare_models,
)


def test_stated_model_has_the_papers_coefficients() -> None:
    np.testing.assert_allclose(build_stated_model().coefficients, (12245.96, 33.33, 2083.33))


def test_table_one_in_eq13_differs_from_the_stated_model() -> None:
    # Eq. 13 by hand from Table I and §2.5 (K_1 = 58, A_a = 3.142e-4, V_a = 1.445e-5).
    gain = 0.2 * 3.142e-4 * 1.4 * 290.0 * 287.1 * 58.0 / 1.445e-5 / 2.4
    table = build_table_model()
    np.testing.assert_allclose(table.coefficients, (gain, 80.0 / 2.4, 0.5 * 1e5 / 2.4))
    comparison = compare_models()
    assert comparison.gain_ratio == pytest.approx(gain / STATED_MODEL_COEFFICIENTS[0])
    assert 999.0 < comparison.gain_ratio < 1001.0
    assert comparison.damping_ratio == pytest.approx(1.0, rel=1e-3)
    assert comparison.stiffness_ratio == pytest.approx(10.0, rel=1e-3)
    assert "x1000" in comparison.describe()


@pytest.mark.parametrize("stiffness", [0.0, 3000.0, 1e5])
def test_discretisation_is_exact_zero_order_hold(stiffness: float) -> None:
    plant = build_stated_model()
    a, b = plant.compute_state_matrices(stiffness)
    ad, bd, *_ = cont2discrete((a, b, np.eye(3), np.zeros((3, 2))), 1e-3, method="zoh")
    ours = plant.discretize(1e-3, stiffness)
    np.testing.assert_allclose(ours[0], ad, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(ours[1], bd, rtol=1e-10, atol=1e-14)


def test_transfer_function_of_the_state_space_form() -> None:
    # Y/U at s = j w from the matrices equals g / (s (M s^2 + f s + c)).
    plant = build_stated_model()
    a, b = plant.compute_state_matrices(0.0)
    for w in (1.0, 30.0, 300.0):
        s = 1j * w
        y_u = np.linalg.solve(s * np.eye(3) - a, b[:, 0])[0]
        b0, a2, a1 = plant.coefficients
        np.testing.assert_allclose(y_u, b0 / (s**3 + a2 * s**2 + a1 * s), rtol=1e-12)


def test_bad_plant_values_are_named() -> None:
    with pytest.raises(ScenarioError, match=r"^LinearPlant\.mass_kg = -1\.0: must be > 0"):
        LinearPlant(
            mass_kg=-1.0,
            damping_N_s_per_m=1.0,
            stiffness_N_per_m=1.0,
            force_rate_gain_N_per_V_s=1.0,
        )


def test_linear_plant_errors_name_the_class_not_a_file_key() -> None:
    """LinearPlant's fields are derived by the [plant] models (only mass_kg is a file key, and
    the schema checks it): a bad value can only come from a direct call, so the message names
    the class. No scenario or job file has a leak_rate key."""
    from pathlib import Path

    good = dict(
        mass_kg=1.0, damping_N_s_per_m=1.0, stiffness_N_per_m=1.0, force_rate_gain_N_per_V_s=1.0
    )
    with pytest.raises(ScenarioError, match=r"^LinearPlant\.leak_rate_1_per_s = -1\.0: must be"):
        LinearPlant(**good, leak_rate_1_per_s=-1.0)
    with pytest.raises(ScenarioError, match=r"^LinearPlant\.damping_N_s_per_m = 0"):
        LinearPlant(**{**good, "damping_N_s_per_m": 0})
    reference = (Path(__file__).parents[2] / "docs" / "schema.md").read_text()
    assert "leak_rate" not in reference
