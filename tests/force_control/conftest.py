"""Shared set-ups of the supervisor's tests: a state reset, in contact, lifted off, and the
closed loop with supervisor parameters switched.

Fixtures that return factories, so a test can build several states (with other values).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from force_control import ControllerConfig, ForceController, simulation
from force_control import _supervisor as sup

SURFACE_M = 0.002  # where the lift-off's surface is [m]


@pytest.fixture
def supervisor() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """(config=None) -> the supervisor's parameters (a copy) and its state, reset at y = 0."""

    def make(config: ControllerConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
        p = ForceController(config or ControllerConfig()).parameters[3].copy()
        s = np.zeros(sup.N_STATE)
        sup.reset_supervisor(p, s, 0.0)
        return p, s

    return make


@pytest.fixture
def in_contact(
    supervisor: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> Callable[..., tuple[np.ndarray, np.ndarray, float]]:
    """(k_s, force_N=10, y=2.3 mm) -> parameters, a state in contact since an onset at force_N
    [N] with a measured secant k_s [N/m], and the piston y [m]."""

    def make(
        k_s: float, force_N: float = 10.0, y: float = 0.0023
    ) -> tuple[np.ndarray, np.ndarray, float]:
        p, s = supervisor()
        sup.observe_contact(p, s, force_N, y)  # onset
        s[sup.S_K_SECANT], s[sup.S_SECANT_SET] = k_s, 1.0
        return p, s, y

    return make


@pytest.fixture
def lift_off() -> Callable[..., float]:
    """(p, s, force_N=10, k_e=3e5) -> the last position in contact [m]: force_N [N] on a
    k_e [N/m] surface at SURFACE_M for 5 samples, then the surface leaves (a lift-off)."""

    def make(p: np.ndarray, s: np.ndarray, force_N: float = 10.0, k_e: float = 3.0e5) -> float:
        y = SURFACE_M + force_N / k_e
        for f in (force_N,) * 5 + (0.0,):
            sup.observe_contact(p, s, f, y)
        return y

    return make


@pytest.fixture
def switch_supervisor(monkeypatch: pytest.MonkeyPatch) -> Callable[[dict[int, float]], None]:
    """(switch) -> None: every controller the simulation builds from now on (in this test) has
    its supervisor parameters `switch` ({P_* index: value}) set, e.g. a rule turned off."""

    def install(switch: dict[int, float]) -> None:
        class Switched(ForceController):
            def __init__(self, config: ControllerConfig) -> None:
                super().__init__(config)
                for index, value in switch.items():
                    self.parameters[3][index] = value

        monkeypatch.setattr(simulation, "ForceController", Switched)

    return install
