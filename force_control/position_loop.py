"""Parameters of the cylinder's inner position loop and its observer.

The paper does not say how the valve is driven from the impedance filter's y_r. We close a
position-velocity-acceleration loop (the classic pneumatic servo law) on a steady-state Kalman
filter of (y, y', F_p, F_e) that reads only what the paper's machine measures: the piston
position and the contact force, each with its noise (the force sensor's stated noise, the
position's `position_noise_rms_m`). The gains place the loop's three poles at -p for the
contact stiffness the controller is designed for, a fixed k_0 (never the estimate k_e_hat,
see `_inner_loop.py`):
    K_a = (3 p M - f) / g,  K_v = (3 p^2 M - c - k_0) / g,  K_p = p^3 M / g.
"""

from __future__ import annotations

from dataclasses import dataclass

from force_control.exceptions import ScenarioError
from robot_description.schema import check_fields, param

__all__ = ["PositionLoopParams"]


@dataclass(frozen=True, kw_only=True)
class PositionLoopParams:
    """Inner loop tuning.

    Attributes:
        pole_rad_s: p, the closed loop's triple pole [rad/s].
        position_noise_rms_m: The position measurement's noise the observer is designed for,
            at least (the sensor's stated position noise when that is larger). 3 um: designed
            for 0.1 um, issue 10's situations missed 21 targets with 0.1 um of position noise
            and 216 with 0.3 um; designed for 3 um, 27 with 0.3 um, 76 with 1 um (the force as
            the observer's input: 42 and 102) [m].
        pressure_force_drift_N_per_sqrt_s: The observer's process noise on the pressure force
            (what the cylinder model leaves out: valve, friction) [N/sqrt(s)].
        contact_force_drift_N_per_sqrt_s: Its process noise on the contact force, a random
            walk in the model [N/sqrt(s)].
        valve_limit_V: The valve command saturates at +-this [V].
        design_stiffness_N_per_m: k_0, the contact stiffness the gains are placed for; it must
            keep K_v >= 0 (k_0 <= 3 p^2 M - c) [N/m].
    """

    pole_rad_s: float = param(200.0, "rad/s", gt=0.0, le=1e4)
    position_noise_rms_m: float = param(3.0e-6, "m", gt=0.0, le=1e-3)
    pressure_force_drift_N_per_sqrt_s: float = param(30.0, "N/sqrt(s)", gt=0.0, le=1e6)
    contact_force_drift_N_per_sqrt_s: float = param(3.0, "N/sqrt(s)", gt=0.0, le=1e6)
    valve_limit_V: float = param(10.0, "V", gt=0.0)
    design_stiffness_N_per_m: float = param(5.0e4, "N/m", ge=0.0, le=1e9)

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)
