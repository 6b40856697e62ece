"""The linear model of the pneumatic servo-polishing system (paper §2.3–2.5, Eq. 1–14).

Piston displacement y [m] grows along the tool axis, into the workpiece. The model is

    M y'' + f y' = F_p - F_e                     (Eq. 10–11, incremental, gravity balanced)
    F_p' = g U - c y'                            (Eq. 2, 5, 9 with K_2 = 0; F_p = A_a dP_a)

so that Y(s)/U(s) = g / (s (M s^2 + f s + c)), the form of Eq. 13 with c = 0.5 K_p and
g = K_d A_a k T_a R K_1 / V_a. The "equivalent spring" c is the chamber's pneumatic stiffness
k P_a A_a^2 / V_a, which is why it enters through the pressure and not as a spring on y: the
transfer function from U and from F_e to y is the same either way, and F_p is what a pressure
sensor on chamber a measures. Contact: F_e = k_e max(0, y - y_e).

Table I put into Eq. 13 does not give the model the paper states in §2.5
(Y/U = 12245.96 / (s^3 + 33.33 s^2 + 2083.33 s)): `compare_models` says by how much. The
stated model is our default (`build_stated_model`), because Table I's g = 2.9e7 N/(V s) would
build the cylinder's whole 125 N in 4 µs per volt, and its c = 0.5 K_p = 5e4 N/m would need a
chamber pressure of 5 MPa at 0.4 MPa supply; the stated c = 5000 N/m is a pneumatic stiffness
at 0.5 MPa, the right order, and it is the model the paper's simulations ran on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from force_control.exceptions import ScenarioError
from robot_description.schema import check_fields, param

__all__ = [
    "GRAVITY_M_S2",
    "STATED_MODEL_COEFFICIENTS",
    "LinearPlant",
    "ModelComparison",
    "PneumaticParams",
    "ValveFlow",
    "build_stated_model",
    "build_table_model",
    "compare_models",
]

FloatArray = NDArray[np.float64]

GRAVITY_M_S2 = 9.81

STATED_MODEL_COEFFICIENTS = (12245.96, 33.33, 2083.33)
"""b0, a2, a1 of the paper's Y/U = b0 / (s^3 + a2 s^2 + a1 s) (§2.5)."""


def _check_positive(owner: str, **values: float) -> None:
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{owner}.{key} = {value!r}: must be a number")
        if not (math.isfinite(value) and value > 0.0):
            raise ScenarioError(f"{owner}.{key} = {value!r}: must be > 0 and finite")


@dataclass(frozen=True, kw_only=True)
class PneumaticParams:
    """Physical parameters of the pneumatic servo-polishing system (paper Table I, §2.5).

    Attributes:
        pipe_diameter_m: Diameter of the gas pipe d_2 [m].
        piston_diameter_m: Cylinder piston diameter D [m].
        rod_diameter_m: Piston rod diameter d [m].
        stroke_m: Cylinder stroke l [m].
        supply_pressure_Pa: Gas source pressure P_s (absolute) [Pa].
        spool_diameter_m: Proportional valve spool diameter d_1 [m].
        equivalent_stiffness_N_per_m: K_p [N/m].
        mass_kg: Piston and load mass M [kg].
        temperature_K: Gas temperature T_a [K].
        gas_constant_J_per_kg_K: R [J/(kg K)].
        valve_gain: K_d, spool displacement per volt (Table I's unitless 0.2).
        viscous_friction_N_s_per_m: f [N s/m].
        heat_capacity_ratio: k [-].
        flow_gain: K_1 of Eq. 5 (§2.5: 58).
        piston_area_m2: A_a (§2.5: 3.142e-4) [m^2].
        chamber_volume_m3: V_a at y = 30 mm (§2.5: 1.445e-5) [m^3].
    """

    pipe_diameter_m: float = param(0.008, "m", gt=0.0)
    piston_diameter_m: float = param(0.020, "m", gt=0.0)
    rod_diameter_m: float = param(0.010, "m", gt=0.0)
    stroke_m: float = param(0.030, "m", gt=0.0)
    supply_pressure_Pa: float = param(0.4e6, "Pa", gt=0.0)
    spool_diameter_m: float = param(0.018, "m", gt=0.0)
    equivalent_stiffness_N_per_m: float = param(1.0e5, "N/m", gt=0.0)
    mass_kg: float = param(2.4, "kg", gt=0.0)
    temperature_K: float = param(290.0, "K", gt=0.0)
    gas_constant_J_per_kg_K: float = param(287.1, "J/(kg K)", gt=0.0)
    valve_gain: float = param(0.2, "-", gt=0.0)
    viscous_friction_N_s_per_m: float = param(80.0, "N s/m", gt=0.0)
    heat_capacity_ratio: float = param(1.4, "-", gt=0.0)
    flow_gain: float = param(58.0, "-", gt=0.0)
    piston_area_m2: float = param(3.142e-4, "m^2", gt=0.0)
    chamber_volume_m3: float = param(1.445e-5, "m^3", gt=0.0)

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)


class ModelComparison(NamedTuple):
    """Ratios Table-I model / stated model of the three coefficients of Y/U."""

    gain_ratio: float
    damping_ratio: float
    stiffness_ratio: float
    table: LinearPlant
    stated: LinearPlant

    def describe(self) -> str:
        """One paragraph for reports and the README."""
        t, s = self.table, self.stated
        return (
            f"Table I in Eq. 13: Y/U = {t.coefficients[0]:.6g} / (s^3 + {t.coefficients[1]:.4g} s^2"
            f" + {t.coefficients[2]:.6g} s); stated (§2.5): {s.coefficients[0]:.6g} / (s^3 + "
            f"{s.coefficients[1]:.4g} s^2 + {s.coefficients[2]:.6g} s). "
            f"Gain x{self.gain_ratio:.4g}, s^2 term x{self.damping_ratio:.4g}, "
            f"s term x{self.stiffness_ratio:.4g}."
        )


@dataclass(frozen=True, kw_only=True)
class ValveFlow:
    """The valve's flow characteristic, for a controller that compensates it (the nonlinear model).

    The linear model's g holds for small openings towards the supply at the operating point;
    the real valve fills and exhausts through the same port with mass flows that depend on the
    chamber pressure (Eq. 3): at 10 N the exhaust to the atmosphere is about 0.3 times the
    choked fill, at 2 N 0.13. A controller that knows this scales its command so that g holds
    both ways (see `_inner_loop.valve_command`).

    Attributes:
        supply_pressure_Pa: P_s (absolute) [Pa].
        atmosphere_Pa: Exhaust pressure [Pa].
        piston_area_m2: A_a [m^2].
        dead_volume_m3: V_0 of V_a = V_0 + A_a y [m^3].
        heat_capacity_ratio: k [-].
        operating_pressure_Pa: P_a at which g was calibrated [Pa].
        operating_position_m: y at which g was calibrated [m].
    """

    supply_pressure_Pa: float
    atmosphere_Pa: float
    piston_area_m2: float
    dead_volume_m3: float
    heat_capacity_ratio: float
    operating_pressure_Pa: float
    operating_position_m: float


@dataclass(frozen=True, kw_only=True)
class LinearPlant:
    """Y(s)/U(s) = g / (s (M s^2 + f s + c)), states x = (y [m], y' [m/s], F_p [N]).

    Attributes:
        mass_kg: Moving mass M [kg].
        damping_N_s_per_m: Viscous friction f [N s/m].
        stiffness_N_per_m: Pneumatic stiffness c [N/m].
        force_rate_gain_N_per_V_s: g, rate of pressure force per valve volt [N/(V s)].
        leak_rate_1_per_s: lambda in F_p' = g U - lambda F_p - c y' (0 with a closed spool) [1/s].
        valve_flow: The valve's flow characteristic, when known (a linearised nonlinear model):
            the controller then compensates it; None: the valve is linear, as modelled.
        coulomb_friction_N: The cylinder's Coulomb friction, when known: the controller's
            force integral then stays slower than its inner loop (see `_adaptive_law`) and
            the inner loop feeds it forward (`_inner_loop.friction_feedforward`) [N].
    """

    mass_kg: float
    damping_N_s_per_m: float
    stiffness_N_per_m: float
    force_rate_gain_N_per_V_s: float
    leak_rate_1_per_s: float = 0.0
    valve_flow: ValveFlow | None = None
    coulomb_friction_N: float = 0.0

    def __post_init__(self) -> None:
        # Not file keys (the [plant] models derive these; their keys are checked by the
        # schema): the messages name the class, as for a direct call.
        _check_positive(
            "LinearPlant",
            mass_kg=self.mass_kg,
            damping_N_s_per_m=self.damping_N_s_per_m,
            stiffness_N_per_m=self.stiffness_N_per_m,
            force_rate_gain_N_per_V_s=self.force_rate_gain_N_per_V_s,
        )
        if not (math.isfinite(self.leak_rate_1_per_s) and self.leak_rate_1_per_s >= 0.0):
            raise ScenarioError(
                f"LinearPlant.leak_rate_1_per_s = {self.leak_rate_1_per_s!r}: must be >= 0 "
                "and finite [1/s]"
            )
        if not (math.isfinite(self.coulomb_friction_N) and self.coulomb_friction_N >= 0.0):
            raise ScenarioError(
                f"LinearPlant.coulomb_friction_N = {self.coulomb_friction_N!r}: must be >= 0 "
                "and finite [N]"
            )

    @property
    def coefficients(self) -> tuple[float, float, float]:
        """(b0, a2, a1) of Y/U = b0 / (s^3 + a2 s^2 + a1 s) (no leak)."""
        m = self.mass_kg
        return (
            self.force_rate_gain_N_per_V_s / m,
            self.damping_N_s_per_m / m,
            self.stiffness_N_per_m / m,
        )

    def compute_state_matrices(self, stiffness_N_per_m: float) -> tuple[FloatArray, FloatArray]:
        """Continuous A (3x3) and B (3x2) in contact with an environment of stiffness k_e.

        Inputs are (U [V], k_e y_e [N]); k_e = 0 is free motion.
        """
        m, f, c = self.mass_kg, self.damping_N_s_per_m, self.stiffness_N_per_m
        k_e = stiffness_N_per_m
        a = np.array(
            [
                [0.0, 1.0, 0.0],
                [-k_e / m, -f / m, 1.0 / m],
                [0.0, -c, -self.leak_rate_1_per_s],
            ]
        )
        b = np.array([[0.0, 0.0], [0.0, 1.0 / m], [self.force_rate_gain_N_per_V_s, 0.0]])
        return a, b

    def discretize(self, dt_s: float, stiffness_N_per_m: float) -> tuple[FloatArray, FloatArray]:
        """Exact zero-order-hold discretisation (Ad 3x3, Bd 3x2) for a step of dt [s]."""
        a, b = self.compute_state_matrices(stiffness_N_per_m)
        block = np.zeros((5, 5))
        block[:3, :3] = a
        block[:3, 3:] = b
        e = expm(block * dt_s)
        return e[:3, :3].copy(), e[:3, 3:].copy()


def build_stated_model(mass_kg: float = PneumaticParams.mass_kg) -> LinearPlant:
    """The paper's stated model (§2.5), realised with Table I's mass M."""
    b0, a2, a1 = STATED_MODEL_COEFFICIENTS
    return LinearPlant(
        mass_kg=mass_kg,
        damping_N_s_per_m=a2 * mass_kg,
        stiffness_N_per_m=a1 * mass_kg,
        force_rate_gain_N_per_V_s=b0 * mass_kg,
    )


def build_table_model(params: PneumaticParams | None = None) -> LinearPlant:
    """Eq. 13 with Table I's values: g = K_d A_a k T_a R K_1 / V_a, c = 0.5 K_p."""
    p = PneumaticParams() if params is None else params
    gain = (
        p.valve_gain
        * p.piston_area_m2
        * p.heat_capacity_ratio
        * p.temperature_K
        * p.gas_constant_J_per_kg_K
        * p.flow_gain
        / p.chamber_volume_m3
    )
    return LinearPlant(
        mass_kg=p.mass_kg,
        damping_N_s_per_m=p.viscous_friction_N_s_per_m,
        stiffness_N_per_m=0.5 * p.equivalent_stiffness_N_per_m,
        force_rate_gain_N_per_V_s=gain,
    )


def compare_models(params: PneumaticParams | None = None) -> ModelComparison:
    """How far Table I in Eq. 13 lies from the stated model, coefficient by coefficient."""
    table, stated = build_table_model(params), build_stated_model()
    ratios = [t / s for t, s in zip(table.coefficients, stated.coefficients, strict=True)]
    return ModelComparison(*ratios, table=table, stated=stated)  # type: ignore[misc, arg-type]
