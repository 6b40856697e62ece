"""Parameters of the safety supervisor that wraps every force law (kernels: `_supervisor.py`).

The supervisor uses only measurements (filtered force, piston position) and the cylinder model,
never the law's estimates, so that a wrong k_e_hat or y_e_hat cannot make the tool press
harder than `force_limit_N`. See `_supervisor.py` for the rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from force_control.exceptions import ScenarioError
from robot_description.schema import check_fields, param

__all__ = ["SupervisorParams"]


@dataclass(frozen=True, kw_only=True)
class SupervisorParams:
    """The supervisor's parameters.

    Attributes:
    approach_speed_m_s: Out of contact the reference deepens at most this fast; None: the
        speed at which an impact on the stiffest surface of the range peaks `impact_margin_N`
        above the setpoint, halved, v = 0.5 dF / sqrt(k_max M); 0: no limit (the law drives
        the approach, as in the paper's simulations). Below a setpoint of `impact_margin_N`
        it is scaled by setpoint / margin (the impact peaks at half the setpoint), until a
        first touch is over (the mean force above `touch_N`) [m/s].
    impact_margin_N: Allowed impact peak above the setpoint (for the default speed); the
        pressure force is also held under the setpoint plus this [N].
    expected_contact_m: Piston position where the first contact is expected (a job: where
        the plan puts the surface); None: anywhere, the whole approach at the approach
        speed [m].
    clearance_m: Above expected_contact_m less this, the approach runs at free_speed_m_s;
        with F_d = 0 before the first contact the tool waits there [m].
    free_speed_m_s: Reference speed far above the expected contact [m/s].
    min_stiffness_N_per_m: Lower end of the stiffness range the supervisor expects [N/m].
    max_stiffness_N_per_m: Upper end; the measured secant stiffness is clamped to the range,
        and before it is measured the supervisor assumes this one [N/m].
    lead_m: Out of contact the reference is at most this far ahead of the piston [m].
    search_delay_s: After a loss of contact, hold at the last position in contact (creeping
        at most impact_margin_N / max_stiffness_N_per_m deeper; after a lift-off, the force
        falling at once from twice the contact threshold, not at all, the pressure vented)
        this long before searching deeper: a surface that comes back where it was under a
        tool that went on searching meets it deep, faster than anything can move (10 s: the
        longest lift-off issue 10 asks for; a tool 20 mm deep meets a 1e5 N/m surface with
        2000 N). Once the touch test (a CUSUM of the force since the loss, `_supervisor.
        detect_touch`) finds the pad still touching (a softer surface, a surface back under
        the held pad), or once a pad thrown off a surface that jumped stiffer is back at the
        hold (extrapolated, not measured), the search starts at once [s].
    search_extension_m: The search extends at most this far beyond the last position in
        contact; None: to the end of the stroke [m].
    force_rate_bound_1_per_s: lambda of F_p' <= lambda (F_cap - F_p) [1/s].
    guard_N: F_cap = force_limit_N - guard_N: the pressure force is held under it, so that
        the noise and the friction about it stay under the limit [N].
    touch_N: Before the first contact, a mean force (50 ms time constant) above this means
        the pad rests on a soft surface: the approach speed is no longer scaled down [N].
    contact_speed_m_s: In contact the reference deepens at most this fast, and retreats at
        most four times as fast (a soft surface needs centimetres; the position loop takes
        them as a ramp, not as a step) [m/s].
    back_off_m: With F_d = 0 ("do not press") the reference stays this far above the piston
        while the pad touches [m].
    throw_speed_m_s: On a cylinder whose valve flow is known (the nonlinear one), a piston
        measured going up faster than this, in contact or within 50 ms of it, is thrown off by
        a surface that jumped stiffer, and the valve exhausts fully: the chamber the piston
        compresses on its way up would throw it back. At least 1.5 times the reference's
        fastest retreat (4 `contact_speed_m_s`) and 6 sqrt(2) times the position noise per
        sample, so that neither fires it [m/s].
    """

    approach_speed_m_s: float | None = param(None, "m/s", ge=0.0, le=1.0)
    impact_margin_N: float = param(5.0, "N", gt=0.0, le=1e3)
    expected_contact_m: float | None = param(None, "m", ge=0.0, le=1.0)
    clearance_m: float = param(1.0e-3, "m", ge=0.0, le=1.0)
    free_speed_m_s: float = param(0.03, "m/s", ge=0.0, le=1.0)
    min_stiffness_N_per_m: float = param(200.0, "N/m", gt=0.0, le=1e9)
    max_stiffness_N_per_m: float = param(3.0e5, "N/m", gt=0.0, le=1e9)
    lead_m: float = param(1.0e-3, "m", gt=0.0, le=0.1)
    search_delay_s: float = param(10.0, "s", ge=0.0, le=3600.0)
    search_extension_m: float | None = param(None, "m", ge=0.0, le=1.0)
    force_rate_bound_1_per_s: float = param(100.0, "1/s", gt=0.0, le=1e4)
    guard_N: float = param(1.0, "N", ge=0.0, le=1e3)
    back_off_m: float = param(0.5e-3, "m", gt=0.0, le=0.1)
    contact_speed_m_s: float = param(0.05, "m/s", gt=0.0, le=10.0)
    touch_N: float = param(0.15, "N", gt=0.0, le=1e3)
    throw_speed_m_s: float = param(0.3, "m/s", gt=0.0, le=100.0)

    def __post_init__(self) -> None:
        check_fields(self, ScenarioError)
        if self.max_stiffness_N_per_m < self.min_stiffness_N_per_m:
            raise ScenarioError(
                f"SupervisorParams.max_stiffness_N_per_m = {self.max_stiffness_N_per_m!r}: "
                f"must be in [{self.min_stiffness_N_per_m:g}, 1e+09] (>= min_stiffness_N_per_m) "
                "[N/m]"
            )

    def resolve_approach_speed_m_s(self, mass_kg: float) -> float:
        """The approach speed limit for a moving mass M [kg] (see `approach_speed_m_s`) [m/s]."""
        if self.approach_speed_m_s is not None:
            return self.approach_speed_m_s
        if not (math.isfinite(mass_kg) and mass_kg > 0.0):
            raise ScenarioError(f"mass {mass_kg!r}: must be > 0 [kg]")
        return 0.5 * self.impact_margin_N / math.sqrt(self.max_stiffness_N_per_m * mass_kg)
