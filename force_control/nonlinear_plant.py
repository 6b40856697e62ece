"""A nonlinear model of the pneumatic cylinder (paper Eq. 1–3, 10), integrated in fine steps.

States: piston displacement y [m], velocity v [m/s], chamber-a pressure P_a [Pa, absolute].

- Valve (Eq. 3, with the subsonic branch of the same Sanville flow function): U > 0 opens the
  supply P_s to chamber a, U < 0 opens chamber a to the atmosphere; the annular port area is
  S = pi d_1 x_v with spool travel x_v = K_x |U|, U saturated at +-U_max.
      q = C_d S P_u / sqrt(T) sqrt(k / R (2 / (k + 1))^((k + 1) / (k - 1)))       choked
      q = C_d S P_u / sqrt(T) sqrt(2 k / (R (k - 1)) (r^(2/k) - r^((k+1)/k)))     r > b_cr
- Chamber a (Eq. 2, adiabatic): P_a' = k R T q / V_a - k P_a A_a y' / V_a, V_a = V_0 + A_a y.
- Chamber b holds a constant pressure that balances the head's weight at one attitude (§2.4:
  "P_b A_b balances the gravity of the front end"); the weight along the axis may differ.
- Piston (Eq. 10): M y'' = (P_a - P_atm) A_a - (P_b - P_atm) A_b + W - f y'
  - F_c tanh(y' / v_c) - F_e, with F_e = k_e max(0, y - y_e) and end stops at 0 and the stroke.

The spool gain K_x is not in Table I; by default it is set so that the small-signal gain at
the operating point equals the stated model's (§2.5), which makes `linearize` and the linear
plant comparable. Coulomb friction has no small-signal linearisation at rest: the comparison
test turns it off, the closed-loop runs keep it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from force_control._control_law import controller_step, record_sample
from force_control._jit import njit
from force_control._validation import check_number
from force_control.exceptions import ScenarioError
from force_control.pneumatic_plant import (
    GRAVITY_M_S2,
    STATED_MODEL_COEFFICIENTS,
    LinearPlant,
    PneumaticParams,
    ValveFlow,
)
from robot_description.schema import check_fields, param

__all__ = ["NonlinearPlantParams", "integrate_open_loop", "linearize", "run_nonlinear_loop"]

ATMOSPHERE_PA = 101325.0
DISCHARGE_COEFFICIENT = 0.628  # C_d of §2.3


def _choked_flow_function(k: float, gas_constant: float) -> float:
    return math.sqrt(k / gas_constant * (2.0 / (k + 1.0)) ** ((k + 1.0) / (k - 1.0)))


@dataclass(frozen=True, kw_only=True)
class NonlinearPlantParams:
    """The nonlinear cylinder's parameters beyond Table I.

    Attributes:
        pneumatic: Table I values.
        coulomb_friction_N: F_c (a low-friction cylinder) [N].
        coulomb_velocity_m_s: v_c, the tanh smoothing of the Coulomb term [m/s].
        valve_limit_V: U_max [V].
        operating_position_m: y at which the spool gain is calibrated, at most the stroke [m].
        operating_force_N: Contact force at that operating point [N].
        spool_gain_m_per_V: K_x; None: calibrated to the stated model's gain [m/V].
        weight_along_axis_N: Head weight along the tool axis; None: the balanced weight M g [N].
    """

    pneumatic: PneumaticParams = field(default_factory=PneumaticParams)
    coulomb_friction_N: float = param(1.0, "N", ge=0.0, le=1e3)
    coulomb_velocity_m_s: float = param(1e-3, "m/s", gt=0.0, le=1.0)
    valve_limit_V: float = param(10.0, "V", gt=0.0, le=1e3)
    operating_position_m: float = param(0.015, "m", ge=0.0)
    operating_force_N: float = param(10.0, "N")
    spool_gain_m_per_V: float | None = param(None, "m/V")
    weight_along_axis_N: float | None = param(None, "N")

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)
        check_number(
            "nonlinear.operating_position_m",
            self.operating_position_m,
            0.0,
            self.pneumatic.stroke_m,
            "m",
        )

    @property
    def rod_side_area_m2(self) -> float:
        """A_b = pi (D^2 - d^2) / 4 [m^2]."""
        p = self.pneumatic
        return math.pi * (p.piston_diameter_m**2 - p.rod_diameter_m**2) / 4.0

    @property
    def dead_volume_m3(self) -> float:
        """V_0 with V_a(30 mm) = Table I's V_a [m^3]."""
        p = self.pneumatic
        return p.chamber_volume_m3 - p.piston_area_m2 * p.stroke_m

    @property
    def balanced_weight_N(self) -> float:
        """M g, balanced by chamber b [N]."""
        return self.pneumatic.mass_kg * GRAVITY_M_S2

    def operating_pressure_Pa(self, contact_force_N: float | None = None) -> float:
        """P_a at rest with the given contact force (weight balanced) [Pa]."""
        force = self.operating_force_N if contact_force_N is None else contact_force_N
        weight = (
            self.balanced_weight_N if self.weight_along_axis_N is None else self.weight_along_axis_N
        )
        p = self.pneumatic
        return ATMOSPHERE_PA + (force + self.balanced_weight_N - weight) / p.piston_area_m2

    def resolved_spool_gain_m_per_V(self) -> float:
        """K_x [m/V]: given, or calibrated to the stated model's small-signal gain."""
        if self.spool_gain_m_per_V is not None:
            return self.spool_gain_m_per_V
        p = self.pneumatic
        volume = self.dead_volume_m3 + p.piston_area_m2 * self.operating_position_m
        target = STATED_MODEL_COEFFICIENTS[0] * p.mass_kg  # g [N/(V s)]
        per_area = (
            DISCHARGE_COEFFICIENT
            * p.supply_pressure_Pa
            / math.sqrt(p.temperature_K)
            * _choked_flow_function(p.heat_capacity_ratio, p.gas_constant_J_per_kg_K)
        )
        chamber = p.piston_area_m2 * p.heat_capacity_ratio * p.gas_constant_J_per_kg_K
        chamber *= p.temperature_K / volume
        return target / (chamber * per_area * math.pi * p.spool_diameter_m)

    def build_vector(self) -> np.ndarray:
        """The parameter vector of the numba right-hand side."""
        p = self.pneumatic
        weight = (
            self.balanced_weight_N if self.weight_along_axis_N is None else self.weight_along_axis_N
        )
        k = p.heat_capacity_ratio
        return np.array(
            [
                p.mass_kg,
                p.viscous_friction_N_s_per_m,
                self.coulomb_friction_N,
                self.coulomb_velocity_m_s,
                p.piston_area_m2,
                self.rod_side_area_m2,
                self.dead_volume_m3,
                p.supply_pressure_Pa,
                ATMOSPHERE_PA,
                ATMOSPHERE_PA + self.balanced_weight_N / self.rod_side_area_m2,
                weight,
                k,
                p.gas_constant_J_per_kg_K,
                p.temperature_K,
                DISCHARGE_COEFFICIENT
                * math.pi
                * p.spool_diameter_m
                * self.resolved_spool_gain_m_per_V(),
                self.valve_limit_V,
                (2.0 / (k + 1.0)) ** (k / (k - 1.0)),
                _choked_flow_function(k, p.gas_constant_J_per_kg_K),
                math.sqrt(2.0 * k / (p.gas_constant_J_per_kg_K * (k - 1.0))),
                p.stroke_m,
            ]
        )


@njit(cache=True)
def _mass_flow(c: np.ndarray, area: float, upstream: float, downstream: float) -> float:
    ratio = downstream / upstream
    scale = area * upstream / math.sqrt(c[13])
    if ratio <= c[16]:
        return scale * c[17]
    root = math.exp(math.log(ratio) / c[11])  # ratio^(1/k): one log and one exp, not two pows
    return scale * c[18] * math.sqrt(max(root * root - ratio * root, 0.0))


@njit(cache=True)
def _derivatives(
    c: np.ndarray, y: float, v: float, pa: float, u: float, k_e: float, y_e: float, d: float
) -> tuple[float, float, float]:
    u = min(max(u, -c[15]), c[15])
    area = c[14] * abs(u)
    if u > 0.0:
        q = _mass_flow(c, area, c[7], pa)
    elif u < 0.0:
        q = -_mass_flow(c, area, pa, c[8]) if pa > c[8] else 0.0
    else:
        q = 0.0
    volume = c[6] + c[4] * y
    k = c[11]
    dpa = k * c[12] * c[13] * q / volume - k * pa * c[4] * v / volume
    contact = k_e * (y - y_e) if y > y_e else 0.0
    force = (pa - c[8]) * c[4] - (c[9] - c[8]) * c[5] + c[10] + d - c[1] * v
    force -= c[2] * math.tanh(v / c[3]) + contact
    return v, force / c[0], dpa


@njit(cache=True)
def _rk4_steps(
    c: np.ndarray, x: np.ndarray, u: float, k_e: float, y_e: float, d: float, h: float, n: int
) -> None:
    y, v, pa = x[0], x[1], x[2]
    for _ in range(n):
        k1 = _derivatives(c, y, v, pa, u, k_e, y_e, d)
        k2 = _derivatives(
            c, y + 0.5 * h * k1[0], v + 0.5 * h * k1[1], pa + 0.5 * h * k1[2], u, k_e, y_e, d
        )
        k3 = _derivatives(
            c, y + 0.5 * h * k2[0], v + 0.5 * h * k2[1], pa + 0.5 * h * k2[2], u, k_e, y_e, d
        )
        k4 = _derivatives(c, y + h * k3[0], v + h * k3[1], pa + h * k3[2], u, k_e, y_e, d)
        y += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        v += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        pa += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        if y < 0.0:
            y, v = 0.0, max(v, 0.0)
        elif y > c[19]:
            y, v = c[19], min(v, 0.0)
    x[0], x[1], x[2] = y, v, pa


@njit(cache=True)
def _open_loop(
    c: np.ndarray, x0: np.ndarray, u: np.ndarray, k_e: float, y_e: float, dt: float, n_sub: int
) -> np.ndarray:
    out = np.empty((u.shape[0] + 1, 3))
    x = x0.copy()
    out[0] = x
    for i in range(u.shape[0]):
        _rk4_steps(c, x, u[i], k_e, y_e, 0.0, dt / n_sub, n_sub)
        out[i + 1] = x
    return out


def integrate_open_loop(
    params: NonlinearPlantParams,
    initial_state: np.ndarray,
    valve_V: np.ndarray,
    dt_s: float,
    *,
    stiffness_N_per_m: float,
    surface_position_m: float,
    substeps: int = 20,
) -> np.ndarray:
    """States (y, v, P_a) at each sample for a valve command held over each sample.

    Args:
        params: The plant.
        initial_state: (y [m], v [m/s], P_a [Pa]).
        valve_V: Command per sample [V].
        dt_s: Sample time [s].
        stiffness_N_per_m: k_e of the environment [N/m].
        surface_position_m: y_e [m].
        substeps: RK4 steps per sample.

    Returns:
        (len(valve_V) + 1) x 3 states, the first the initial state.
    """
    return _open_loop(
        params.build_vector(),
        np.asarray(initial_state, dtype=float),
        np.asarray(valve_V, dtype=float),
        float(stiffness_N_per_m),
        float(surface_position_m),
        float(dt_s),
        int(substeps),
    )


def linearize(params: NonlinearPlantParams, position_m: float, pressure_Pa: float) -> LinearPlant:
    """The linear plant of small positive valve signals about rest at (y, P_a).

    With the spool closed and the inflow choked, dq/dP_a = 0 (K_2 = 0 of Eq. 8 -> 9, no leak),
    the chamber's pneumatic stiffness is c = k P_a A_a^2 / V_a and g = A_a k R T / V_a dq/dU.
    """
    p = params.pneumatic
    volume = params.dead_volume_m3 + p.piston_area_m2 * position_m
    k = p.heat_capacity_ratio
    dq_du = (
        DISCHARGE_COEFFICIENT
        * math.pi
        * p.spool_diameter_m
        * params.resolved_spool_gain_m_per_V()
        * p.supply_pressure_Pa
        / math.sqrt(p.temperature_K)
        * _choked_flow_function(k, p.gas_constant_J_per_kg_K)
    )
    return LinearPlant(
        mass_kg=p.mass_kg,
        damping_N_s_per_m=p.viscous_friction_N_s_per_m,
        stiffness_N_per_m=k * pressure_Pa * p.piston_area_m2**2 / volume,
        force_rate_gain_N_per_V_s=p.piston_area_m2
        * k
        * p.gas_constant_J_per_kg_K
        * p.temperature_K
        / volume
        * dq_du,
        valve_flow=ValveFlow(
            supply_pressure_Pa=p.supply_pressure_Pa,
            atmosphere_Pa=ATMOSPHERE_PA,
            piston_area_m2=p.piston_area_m2,
            dead_volume_m3=params.dead_volume_m3,
            heat_capacity_ratio=k,
            operating_pressure_Pa=pressure_Pa,
            operating_position_m=position_m,
        ),
        coulomb_friction_N=params.coulomb_friction_N,
    )


@njit
def run_nonlinear_loop(
    c: np.ndarray,
    params: tuple,
    states: tuple,
    k_e: np.ndarray,
    y_e: np.ndarray,
    f_d: np.ndarray,
    noise: np.ndarray,
    hold: int,
    disturbance: np.ndarray,
    x0: np.ndarray,
    dt: float,
    n_sub: int,
    out: np.ndarray,
) -> None:
    """The closed loop with the nonlinear plant (RK4, n_sub steps per controller sample).

    `disturbance` is a force on the piston along the tool axis [N] (as in the linear loop).
    """
    x = x0.copy()
    f_meas = 0.0
    for k in range(f_d.shape[0]):
        gap = x[0] - y_e[k]
        f_true = k_e[k] * gap if gap > 0.0 else 0.0
        if k % hold == 0:  # a new sensor reading; held until the next
            f_meas = f_true + noise[k, 0]
        u = controller_step(params, states, f_meas, x[0] + noise[k, 1], f_d[k])
        record_sample(out, k, states, f_true, f_meas, x[0], u)
        _rk4_steps(c, x, u, k_e[k], y_e[k], disturbance[k], dt / n_sub, n_sub)
