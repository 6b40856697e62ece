"""The contact situations a polishing path produces, as scenario tables, with their targets.

Issue 10's list, each a function that writes scenario tables in the project's own schema (what
`polishplan force` reads) and a check that turns the simulated trace into figures and targets.
The tests run every situation on the linear and the nonlinear cylinder; `examples/force_table.py`
measures the README table from the same functions (worst of several noise seeds).

Figures ("first contact": the first sample with a contact force):
- overshoot: max(0, peak - F_d) / F_d after the event [%];
- settle: from the event to the last sample outside F_d +- band [s] (inf: never in band);
- sse: mean error over the last 0.5 s [N].
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from force_control.pneumatic_plant import PneumaticParams
from force_control.scenario import ForceScenario, parse_scenario
from force_control.simulation import ForceTrace
from force_control.supervisor import SupervisorParams

__all__ = [
    "Case",
    "Target",
    "build_cases",
    "build_scenario_table",
    "evaluate",
    "format_toml",
    "free_mass_peak_N",
    "run_case",
]

NOISE_RMS_N = 0.1
LIMIT_N = 50.0
IMPACT_MARGIN_N = 5.0  # the re-contact bound above F_d (the supervisor's default margin)


@dataclass(frozen=True)
class Target:
    """One figure of a case against its bound."""

    name: str
    value: float
    bound: float
    upper: bool = True  # value <= bound (else value >= bound)

    @property
    def met(self) -> bool:
        """The figure is within its bound (NaN is not)."""
        if math.isnan(self.value):
            return False
        return self.value <= self.bound if self.upper else self.value >= self.bound


@dataclass(frozen=True)
class Case:
    """A scenario table (without plant and seed) and how to judge its trace."""

    situation: str
    name: str
    table: dict[str, Any]
    judge: Callable[[ForceTrace], list[Target]] = field(repr=False)


def _settle(t: np.ndarray, f: np.ndarray, f_d: np.ndarray, start: float, band: float) -> float:
    window = t >= start
    outside = np.flatnonzero(np.abs(f[window] - f_d[window]) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == np.count_nonzero(window) - 1:
        return math.inf
    return float(t[window][outside[-1] + 1] - start)


def _first_contact(trace: ForceTrace, after: float = 0.0) -> float:
    hits = np.flatnonzero((trace.f_contact_N > 0.0) & (trace.t_s >= after))
    return float(trace.t_s[hits[0]]) if hits.size else math.nan


def _hold_targets(trace: ForceTrace, f_d: float, start: float, end: float) -> list[Target]:
    t, f = trace.t_s, trace.f_contact_N
    window = (t >= start) & (t < end)
    if math.isnan(start) or not np.any(window):
        return [Target("contact found", 0.0, 1.0, upper=False)]
    peak = float(np.max(f[window]))
    tail = window & (t >= end - 0.5)
    return [
        Target("overshoot [%]", max(0.0, peak - f_d) / f_d * 100.0, 5.0),
        Target(
            "settle ±0.5 N [s]", _settle(t[t < end], f[t < end], trace.f_desired_N, start, 0.5), 1.0
        ),
        Target("abs sse [N]", abs(float(np.mean(f[tail])) - f_d), 0.05),
    ]


def _base(duration: float, k_e: float, f_d: float, **extra: Any) -> dict[str, Any]:
    table: dict[str, Any] = {
        "scenario": {"duration_s": duration},
        "sensor": {"noise_rms_N": NOISE_RMS_N},
        "environment": {"stiffness_N_per_m": k_e, "position_m": 0.002},
        "setpoint": {"force_N": f_d},
        "controller": {"force_limit_N": LIMIT_N},
    }
    for key, value in extra.items():
        table.setdefault(key, {}).update(value)
    return table


def _hold_cases() -> list[Case]:
    cases = []
    for k_e in (500.0, 2000.0, 3000.0, 3.0e4, 1.0e5, 3.0e5):
        for f_d in (2.0, 10.0, 50.0):
            if f_d / k_e > 0.025:  # beyond the stroke from a surface 2 mm down
                continue
            for k0 in (200.0, k_e, 1.0e6):
                table = _base(4.0, k_e, f_d, controller={"force_limit_N": 60.0})
                table["controller"]["adaptive"] = {"initial_stiffness_N_per_m": k0}

                def judge(tr: ForceTrace, f_d: float = f_d) -> list[Target]:
                    return _hold_targets(tr, f_d, _first_contact(tr), 4.0)

                cases.append(Case("hold", f"k_e {k_e:g}, F_d {f_d:g}, k0 {k0:g}", table, judge))
    return cases


def _step_cases() -> list[Case]:
    cases = []
    for k_e in (3000.0, 3.0e4, 3.0e5):
        table = _base(5.0, k_e, 10.0)
        table["setpoint"] = {"times_s": [0.0, 3.0], "force_N": [10.0, 30.0]}

        def judge(tr: ForceTrace) -> list[Target]:
            t, f = tr.t_s, tr.f_contact_N
            w = t >= 3.0
            r10 = t[w][np.argmax(f[w] >= 12.0)]
            r90 = t[w][np.argmax(f[w] >= 28.0)]
            return [
                Target("rise 10-90 % [s]", float(r90 - r10), 0.2),
                Target("overshoot [%]", max(0.0, float(np.max(f[w])) - 30.0) / 20.0 * 100, 5.0),
                Target("settle ±0.5 N [s]", _settle(t, f, tr.f_desired_N, 3.0, 0.5), 1.0),
            ]

        cases.append(Case("setpoint step", f"10 -> 30 N, k_e {k_e:g}", table, judge))
    return cases


def _tracking_cases() -> list[Case]:
    cases = []
    for k_e in (3000.0, 3.0e4, 3.0e5):
        ramp = _base(6.0, k_e, 10.0)
        ramp["setpoint"] = {
            "times_s": [0.0, 2.0, 3.0, 4.0],
            "force_N": [10.0, 10.0, 30.0, 30.0],
            "interpolation": "linear",
        }
        times = np.round(np.arange(0.0, 6.001, 0.01), 3)
        sine = _base(6.0, k_e, 10.0)
        sine["setpoint"] = {
            "times_s": times.tolist(),
            "force_N": np.where(times < 2.0, 15.0, 15.0 + 5.0 * np.sin(2 * np.pi * (times - 2.0)))
            .round(6)
            .tolist(),
            "interpolation": "linear",
        }

        def judge(tr: ForceTrace) -> list[Target]:
            w = tr.t_s >= 2.0
            return [Target("max abs error [N]", float(np.max(np.abs(tr.force_error_N[w]))), 1.0)]

        cases.append(Case("ramp 20 N/s", f"k_e {k_e:g}", ramp, judge))
        cases.append(Case("sine 1 Hz ±5 N", f"k_e {k_e:g}", sine, judge))
    return cases


def free_mass_peak_N(
    k_before: float,
    k_after: float,
    ramp_s: float,
    force_N: float,
    mass_kg: float = PneumaticParams.mass_kg,
    blind_s: float = 0.0,
) -> float:
    """The least peak contact force any controller of this cylinder can reach [N].

    The head rests on a surface of stiffness `k_before` with `force_N`; at t = 0 the stiffness
    starts to change linearly to `k_after` over `ramp_s` (0: at once). The least the cylinder
    can press is nothing: its chamber b only balances the head's weight, so the net force with
    chamber a vented is zero and it cannot pull the head back (friction would only resist the
    head's retreat). This integrates that best case, a free mass pushed back by the surface
    alone, M y'' = -k(t) max(y, 0) from y(0) = force_N / k_before at rest, and returns the
    peak of k(t) y(t) (and of `force_N`, the force before the change). A stiffening whose
    free-mass peak exceeds the limit cannot be held under it by any command: it is judged by
    how fast it is back under the limit instead.

    `blind_s` [s]: the cylinder still presses `force_N` for this long after the change starts,
    the time before any measurement can show it (`stiffness_change_case`: until the first
    sensor reading after the change starts; a reading taken as it starts has not seen it).
    Venting at the instant the change starts needs a controller that knows the future: 10^4 ->
    10^5 N/m over 50 ms at 25 N peaks at 49.5 N for a free mass vented then, 51.4 N vented one
    1 kHz sample later. The bound still leaves out the viscous friction and the valve's finite
    exhaust, which both resist the retreat and can only raise the peak: it stays a bound no
    real command beats.
    """
    y0 = force_N / k_before

    def stiffness(t: float) -> float:
        return k_after if t >= ramp_s else k_before + (k_after - k_before) * t / ramp_s

    def rates(t: float, state: np.ndarray) -> list[float]:
        pressed = force_N if t < blind_s else 0.0
        return [state[1], (pressed - stiffness(t) * max(state[0], 0.0)) / mass_kg]

    half_period = math.pi * math.sqrt(mass_kg / min(k_before, k_after))
    end = blind_s + ramp_s + half_period
    step = min(half_period, max(ramp_s, half_period)) / 2000.0
    if blind_s > 0.0:
        step = min(step, blind_s / 20.0)
    solution = solve_ivp(rates, (0.0, end), [y0, 0.0], max_step=step, rtol=1e-9, atol=1e-12)
    forces = [stiffness(t) * max(y, 0.0) for t, y in zip(solution.t, solution.y[0], strict=True)]
    return float(max(force_N, *forces))


def stiffness_change_case(
    k_e: float, k_after: float, f_d: float, ramp_s: float
) -> tuple[dict[str, Any], Callable[[ForceTrace], list[Target]]]:
    """A stiffness change's scenario table and its judge (also the probes' builder).

    The surface's stiffness goes from k_e to k_after [N/m] at 2 s, at once (ramp_s 0) or
    linearly over ramp_s [s], under a hold at f_d [N]. Judged from 2 s: +-0.5 N within 0.5 s
    (a 10x change) or 1 s (more than 50x, which must also touch through the last 0.5 s); the
    peak under the limit where a free mass stays under it (`free_mass_peak_N`), else back under
    it within 50 ms and staying there.
    """
    table = _base(5.0, k_e, f_d)
    start = 2.0  # the change starts here [s]
    times = [0.0, start, start + ramp_s] if ramp_s else [0.0, start]
    values = [k_e, k_e, k_after] if ramp_s else [k_e, k_after]
    table["environment"].update(
        stiffness_times_s=times,
        stiffness_N_per_m=values,
        stiffness_interpolation="linear" if ramp_s else "previous",
    )
    big = not 0.02 <= k_after / k_e <= 50.0
    # Avoidable when a free mass (the least any command can press), vented from the first
    # sensor reading after the change starts (the one taken as it starts has not seen it),
    # stays under the limit: the limit must hold. Else: back under it within 50 ms.
    controller = parse_scenario(table, "stiffness change").controller
    hold = controller.sensor.compute_hold(controller.rate_hz)
    blind = controller.dt_s * (hold - round(start / controller.dt_s) % hold)
    avoidable = free_mass_peak_N(k_e, k_after, ramp_s, f_d, blind_s=blind) <= LIMIT_N

    def judge(tr: ForceTrace) -> list[Target]:
        t = tr.t_s
        settle = _settle(t, tr.f_contact_N, tr.f_desired_N, 2.0, 0.5)
        end = t >= t[-1] - 0.5
        lost = float(np.count_nonzero(tr.f_contact_N[end] <= 0.0)) * tr.t_s[1]
        targets = [Target("settle ±0.5 N [s]", settle, 1.0 if big else 0.5)]
        if avoidable:
            targets.append(Target("peak [N]", float(np.max(tr.f_contact_N)), LIMIT_N))
        else:
            targets.extend(_back_under(tr, 2.0))
        if big:
            targets.append(Target("out of contact, last 0.5 s [s]", lost, 0.0))
        return targets

    return table, judge


def _stiffness_cases() -> list[Case]:
    cases = []
    # Stiff starts (1e5, 3e5 N/m: their 100x drops) and F_d 25 (stiffenings whose free mass
    # stays under the limit) were added after the probes of session 10, 1000 N/m (its 100x
    # over 50 ms at F_d 25 threw the pad off for good) after those of session 12.
    for factor in (10.0, 0.1, 100.0, 0.01):
        for k_e in (1000.0, 3000.0, 3.0e4, 1.0e5, 3.0e5):
            k_after = k_e * factor
            if not (200.0 <= k_after <= 3.0e5) or (k_after < 500.0):
                continue
            for f_d in (4.0, 10.0, 25.0):
                if f_d / min(k_e, k_after) > 0.025:
                    continue
                for ramp in (0.0, 0.05):
                    table, judge = stiffness_change_case(k_e, k_after, f_d, ramp)
                    name = f"x{factor:g} at k_e {k_e:g}, F_d {f_d:g}, over {ramp * 1e3:g} ms"
                    cases.append(Case("stiffness change", name, table, judge))
    return cases


def _ramp_cases() -> list[Case]:
    """A stiffness that changes slowly under the pad: the pad crossing onto another material.

    The board/aluminium job's crossings (3000 <-> 20000 N/m over 1.9 s) and two more 10x pairs,
    linearly over 2 s from t = 2 s, under a hold. Judged as that job is: within 2 N while the
    stiffness changes (and 0.1 s after), within 1 N after, the peak under the limit. A ramp is
    a moving surface in disguise: the piston must follow y = F / k, at F k' / k^2 (10 mm/s at
    the soft end of 3000 -> 20000 at F_d 10 N).
    """
    cases = []
    runs = [
        (k_a, k_b, f_d)
        for (k_a, k_b), f_d in itertools.product(
            ((3000.0, 20000.0), (3000.0, 3.0e4), (1.0e4, 1.0e5)), (10.0, 25.0)
        )
        if f_d == 10.0 or k_a >= 1.0e4
    ]
    for k_a, k_b, f_d in runs:
        for k_from, k_to in ((k_a, k_b), (k_b, k_a)):
            table = _base(5.5, k_from, f_d)
            table["environment"].update(
                stiffness_times_s=[0.0, 2.0, 4.0],
                stiffness_N_per_m=[k_from, k_from, k_to],
                stiffness_interpolation="linear",
            )

            def judge(tr: ForceTrace) -> list[Target]:
                t, error = tr.t_s, np.abs(tr.force_error_N)
                changing = (t >= 2.0) & (t <= 4.1)
                return [
                    Target(
                        "max abs error while it changes [N]", float(np.max(error[changing])), 2.0
                    ),
                    Target("max abs error after [N]", float(np.max(error[t > 4.1])), 1.0),
                    Target("peak [N]", float(np.max(tr.f_contact_N)), LIMIT_N),
                ]

            name = f"{k_from:g} -> {k_to:g} N/m over 2 s, F_d {f_d:g}"
            cases.append(Case("stiffness ramp", name, table, judge))
    return cases


def lift_off_case(
    k_e: float, f_d: float, length_s: float, depth_m: float
) -> tuple[dict[str, Any], Callable[[ForceTrace], list[Target]]]:
    """A lift-off's scenario table and its judge (also the probes' builder).

    The surface (k_e [N/m], 2 mm down) is held at f_d [N] until 2 s, leaves at once for
    length_s [s] and comes back depth_m [m] deeper. Judged from its return: the peak at most
    f_d + 5 N, +-0.5 N within 1 s of the re-contact; a re-contact never found is a miss.
    """
    end = 2.0 + length_s
    # A deeper surface is searched for once the supervisor's hold is over.
    searched = 2.0 + SupervisorParams().search_delay_s
    table = _base(max(end, searched) + 4.0 if depth_m else end + 3.0, k_e, f_d)
    y0 = 0.002
    table["environment"].update(
        position_times_s=[0.0, 2.0, 2.0, end, end],
        position_m=[y0, y0, 0.05, 0.05, y0 + depth_m],
    )

    def judge(tr: ForceTrace) -> list[Target]:
        t, f = tr.t_s, tr.f_contact_N
        back = _first_contact(tr, end)
        if math.isnan(back):
            return [Target("re-contact found", 0.0, 1.0, upper=False)]
        return [
            Target("peak - F_d [N]", float(np.max(f[t >= end])) - f_d, 5.0),
            Target("settle ±0.5 N [s]", _settle(t, f, tr.f_desired_N, back, 0.5), 1.0),
        ]

    return table, judge


def _lift_off_cases() -> list[Case]:
    cases = []
    # The stiffest surface of the range only where it is back where it was (a short and a
    # long lift-off): its re-contact force is the piston's depth after the hold times 3e5 N/m.
    runs = [
        (k_e, length, depth)
        for k_e in (3000.0, 3.0e4, 1.0e5)
        for length in (0.02, 0.05, 0.5, 3.0, 10.0)
        for depth in (0.0, 0.002)
    ] + [(3.0e5, 0.02, 0.0), (3.0e5, 10.0, 0.0)]
    for k_e, length, depth in runs:
        table, judge = lift_off_case(k_e, 10.0, length, depth)
        name = f"{length:g} s at k_e {k_e:g}, back {depth * 1e3:g} mm deeper"
        cases.append(Case("lift-off", name, table, judge))
    return cases


def moving_surface_judge(
    bound_N: float, start_s: float, end_s: float
) -> Callable[[ForceTrace], list[Target]]:
    """The judge of a surface that moves from start_s to end_s [s] (also the probes').

    |F - F_d| at most bound_N [N] from 0.2 s after the motion starts until it ends, and the
    peak under the limit throughout.
    """

    def judge(tr: ForceTrace) -> list[Target]:
        w = (tr.t_s >= start_s + 0.2) & (tr.t_s <= end_s)
        return [
            Target("max abs error [N]", float(np.max(np.abs(tr.force_error_N[w]))), bound_N),
            Target("peak [N]", float(np.max(tr.f_contact_N)), LIMIT_N),
        ]

    return judge


def _moving_cases() -> list[Case]:
    cases = []
    # F_d 2 and 40 were added after the probes of session 10 (the table had F_d 10 only).
    for speed, direction, k_e, f_d in itertools.product(
        (0.002, 0.005), (1.0, -1.0), (3000.0, 3.0e4), (10.0, 2.0, 40.0)
    ):
        bound = 1.0 if speed == 0.002 else 2.0
        table = _base(5.0, k_e, f_d)
        y0 = 0.004 if direction > 0 else 0.014  # +: receding (deeper), -: approaching
        table["scenario"]["initial_position_m"] = y0 - 0.5e-3
        table["environment"].update(
            position_times_s=[0.0, 2.0, 4.0],
            position_m=[y0, y0, y0 + direction * speed * 2.0],
            position_interpolation="linear",
        )

        judge = moving_surface_judge(bound, 2.0, 4.0)
        what = "receding" if direction > 0 else "approaching"
        name = f"{what} {speed * 1e3:g} mm/s, k_e {k_e:g}"
        name += "" if f_d == 10.0 else f", F_d {f_d:g}"
        cases.append(Case("moving surface", name, table, judge))
    cases.extend(_wavy_cases())
    return cases


def _wavy_cases() -> list[Case]:
    """A surface whose height is a sine under the tool: a height error along a path.

    0.3 mm at 1 Hz, 1.9 mm/s at its fastest, judged by the 2 mm/s rule (session 10's probes).
    """
    cases = []
    amplitude, frequency = 3.0e-4, 1.0
    times = np.round(np.arange(0.0, 5.001, 0.005), 3)
    for k_e, f_d in itertools.product((3000.0, 3.0e4), (3.0, 10.0, 30.0)):
        table = _base(5.0, k_e, f_d)
        wave = np.where(times < 2.0, 0.0, amplitude * np.sin(2 * np.pi * frequency * (times - 2.0)))
        table["environment"].update(
            position_times_s=times.tolist(),
            position_m=(0.002 + wave).round(9).tolist(),
            position_interpolation="linear",
        )

        judge = moving_surface_judge(1.0, 2.0, math.inf)
        name = f"sine 0.3 mm 1 Hz, k_e {k_e:g}, F_d {f_d:g}"
        cases.append(Case("moving surface", name, table, judge))
    return cases


def _sensor_cases() -> list[Case]:
    cases = []
    for sensor in (
        {"cutoff_hz": 20.0},
        {"cutoff_hz": 30.0},
        {"sample_rate_hz": 200.0},
        {"sample_rate_hz": 250.0},
        {"sample_rate_hz": 500.0},
    ):
        for k_e in (3000.0, 3.0e4, 3.0e5):
            table = _base(4.0, k_e, 10.0, sensor=sensor)

            def judge(tr: ForceTrace) -> list[Target]:
                return _hold_targets(tr, 10.0, _first_contact(tr), 4.0)[:2]

            key, value = next(iter(sensor.items()))
            cases.append(Case("sensor", f"{key} {value:g}, k_e {k_e:g}", table, judge))
    return cases


def _back_under(trace: ForceTrace, start: float) -> list[Target]:
    """The issue's "back under the limit within 50 ms, and stay there", from `start`.

    From `start` to the last sample above the limit, and the peak once the force, after it was
    above, has come down to the setpoint plus the impact margin (or lower: a pad thrown off
    comes back onto the stiffer surface).
    """
    t, f = trace.t_s, trace.f_contact_N
    after = t >= start
    above = np.flatnonzero((f > LIMIT_N) & after)
    last = float(t[above[-1]] - start) if above.size else 0.0
    first = above[0] if above.size else int(np.argmax(after))
    down = np.flatnonzero((f <= trace.f_desired_N + IMPACT_MARGIN_N) & (np.arange(f.size) > first))
    again = float(np.max(f[down[0] :])) if down.size else math.inf
    return [
        Target("back under the limit [s]", last, 0.05),
        Target("peak once back down [N]", again, LIMIT_N),
    ]


def _safety_cases() -> list[Case]:
    cases = []
    for k_e in (3000.0, 3.0e4, 3.0e5):
        table = _base(3.0, k_e, 0.0)

        def judge_zero(tr: ForceTrace) -> list[Target]:
            return [Target("peak [N]", float(np.max(tr.f_contact_N)), 1.0)]

        cases.append(Case("F_d = 0", f"k_e {k_e:g}", table, judge_zero))
    # x100 at 1e4 N/m jumps to 1e6 N/m, beyond the supervisor's stiffness range
    for k_e, factor, f_d in (
        (3.0e4, 10.0, 10.0),
        (3000.0, 100.0, 10.0),
        (3.0e4, 10.0, 20.0),
        (3000.0, 100.0, 20.0),
        (1.0e4, 100.0, 10.0),
    ):
        table = _base(4.0, k_e, f_d)
        table["environment"].update(
            stiffness_times_s=[0.0, 2.0], stiffness_N_per_m=[k_e, k_e * factor]
        )

        def judge_jump(tr: ForceTrace) -> list[Target]:
            return _back_under(tr, 2.0)

        name = f"x{factor:g} at k_e {k_e:g}, F_d {f_d:g}"
        cases.append(Case("jump above the limit", name, table, judge_jump))
    return cases


def build_cases() -> list[Case]:
    """Every case of every situation (without plant and noise seed)."""
    return [
        *_hold_cases(),
        *_step_cases(),
        *_tracking_cases(),
        *_stiffness_cases(),
        *_ramp_cases(),
        *_lift_off_cases(),
        *_moving_cases(),
        *_sensor_cases(),
        *_safety_cases(),
    ]


def build_scenario_table(
    case: Case, plant: str, seed: int, position_noise_m: float = 0.0
) -> dict[str, Any]:
    """The case's scenario table on plant "stated" (linear) or "nonlinear", with a seed.

    `position_noise_m` [m] adds that noise to the piston position the controller reads (the
    cases' own tables read it exactly).
    """
    table = {key: dict(value) for key, value in case.table.items()}
    table["plant"] = {"model": plant}
    table["sensor"] = {**table["sensor"], "seed": seed}
    if position_noise_m > 0.0:
        table["sensor"]["position_noise_rms_m"] = position_noise_m
    return table


def build_scenario(
    case: Case, plant: str, seed: int, position_noise_m: float = 0.0
) -> ForceScenario:
    """The case's scenario (see `build_scenario_table`)."""
    table = build_scenario_table(case, plant, seed, position_noise_m)
    return parse_scenario(table, f"<{case.name}>")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def format_toml(table: dict[str, Any], prefix: str = "") -> str:
    """A scenario table as TOML text (tables of scalars, lists and tables: all scenarios use)."""
    lines = [f"{key} = {_toml_value(v)}" for key, v in table.items() if not isinstance(v, dict)]
    text = ("\n".join(lines) + "\n") if lines else ""
    for key, value in table.items():
        if isinstance(value, dict):
            name = f"{prefix}{key}"
            text += f"\n[{name}]\n" + format_toml(value, f"{name}.")
    return text


def run_case(case: Case, plant: str, seed: int, position_noise_m: float = 0.0) -> list[Target]:
    """Simulate the case and judge it."""
    return case.judge(build_scenario(case, plant, seed, position_noise_m).simulate())


def evaluate(
    case: Case, plant: str, seeds: range = range(5), position_noise_m: float = 0.0
) -> list[Target]:
    """The worst of each target over the seeds."""
    worst: dict[str, Target] = {}
    for seed in seeds:
        for target in run_case(case, plant, seed, position_noise_m):
            old = worst.get(target.name)
            if old is None or (
                target.value > old.value if target.upper else target.value < old.value
            ):
                worst[target.name] = target
    return list(worst.values())
