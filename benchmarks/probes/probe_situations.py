"""Probe issue 10's targets between and beyond the situation table's values.

Each probe family builds `force_control.situations.Case`s with the table's own builders, bounds
and judges (`lift_off_case`, `stiffness_change_case`, `moving_surface_judge`, ...), runs each on
both plants over 5 noise seeds and prints the worst figure of each target with the seed that
gave it; a `!` marks a miss.
Misses are appended as JSON lines to $OUT when it is set.

Run from a worktree: .venv/bin/python benchmarks/probes/probe_situations.py FAMILY [FAMILY ...]
(families: the keys of FAMILIES). Env: ONLY (a substring of the case name), SEEDS, FD, KE, LEN,
DEPTH, PAIRS ('k_before>k_after,...', the stiffness family).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

from force_control.scenario import parse_scenario
from force_control.simulation import ForceTrace
from force_control.situations import (
    Case,
    Target,
    _base,
    _first_contact,
    _hold_targets,
    _settle,
    build_scenario_table,
    lift_off_case,
    moving_surface_judge,
    stiffness_change_case,
)

SEEDS = range(int(os.environ.get("SEEDS", "5")))
PLANTS = ("stated", "nonlinear")
OUT = os.environ.get("OUT", "")  # a JSON-lines file the misses are appended to ("": none)


# ---------------------------------------------------------------- running


def run(cases: list[Case], family: str) -> None:
    """Worst of SEEDS per target per plant; print one line per case and plant, log misses."""
    for case in cases:
        for plant in PLANTS:
            worst: dict[str, tuple[Target, int]] = {}
            for seed in SEEDS:
                table = build_scenario_table(case, plant, seed)
                try:
                    trace = parse_scenario(table, case.name).simulate()
                except Exception as exc:  # a scenario the schema refuses is reported, not a miss
                    print(f"{family} | {case.name} | {plant} | ERROR {type(exc).__name__}: {exc}")
                    break
                for target in case.judge(trace):
                    old = worst.get(target.name)
                    worse = old is None or (
                        target.value > old[0].value if target.upper else target.value < old[0].value
                    )
                    nan = old is not None and math.isnan(target.value) > math.isnan(old[0].value)
                    if worse or nan:
                        worst[target.name] = (target, seed)
            figures = "; ".join(
                f"{t.name} {t.value:.3g}{'' if t.met else ' !'} (s{s})" for t, s in worst.values()
            )
            print(f"{family} | {case.situation} | {case.name} | {plant} | {figures}", flush=True)
            for t, s in worst.values():
                if OUT and not t.met:
                    with open(OUT, "a") as fh:
                        fh.write(
                            json.dumps(
                                {
                                    "family": family,
                                    "situation": case.situation,
                                    "case": case.name,
                                    "plant": plant,
                                    "target": t.name,
                                    "value": t.value,
                                    "bound": t.bound,
                                    "upper": t.upper,
                                    "seed": s,
                                }
                            )
                            + "\n"
                        )


# ---------------------------------------------------------------- holds


def hold_cases() -> list[Case]:
    """Holds at stiffnesses and setpoints between the table's, k0 at its bounds and the truth."""
    cases = []
    k_list = [float(k) for k in os.environ.get("KE", "700,2000,7000,2e4,7e4,2e5").split(",")]
    f_list = [float(f) for f in os.environ.get("FD", "2,2.5,3.5,8,15,35,48").split(",")]
    for k_e in k_list:
        for f_d in f_list:
            if f_d / k_e > 0.025:
                continue
            for k0 in (200.0, k_e, 1.0e6):
                table = _base(4.0, k_e, f_d, controller={"force_limit_N": 60.0})
                table["controller"]["adaptive"] = {"initial_stiffness_N_per_m": k0}

                def judge(tr: ForceTrace, f_d: float = f_d) -> list[Target]:
                    return _hold_targets(tr, f_d, _first_contact(tr), 4.0)

                cases.append(Case("hold", f"k_e {k_e:g}, F_d {f_d:g}, k0 {k0:g}", table, judge))
    return cases


# ---------------------------------------------------------------- moving surfaces


def _bound_for(speed: float, k_e: float) -> float:
    """The issue's bound: 1 N at <= 2 mm/s on k_e <= 3e4, else 2 N (<= 5 mm/s)."""
    return 1.0 if speed <= 0.002 + 1e-12 and k_e <= 3.0e4 else 2.0


def moving_cases() -> list[Case]:
    """Constant-speed surfaces, as the table's but at other stiffnesses, setpoints and speeds."""
    cases = []
    runs = [(0.002, k) for k in (1000.0, 7000.0, 2.0e4, 3.0e4)]
    runs += [(0.005, k) for k in (1000.0, 7000.0, 3.0e4, 1.0e5, 3.0e5)]
    f_list = [float(f) for f in os.environ.get("FD", "2,5,10,20,40").split(",")]
    for speed, k_e in runs:
        for direction in (1.0, -1.0):
            for f_d in f_list:
                if f_d / k_e > 0.012:  # the surface moves 10 mm at most; keep within the stroke
                    continue
                table = _base(5.0, k_e, f_d)
                y0 = 0.004 if direction > 0 else 0.014
                table["scenario"]["initial_position_m"] = y0 - 0.5e-3
                table["environment"].update(
                    position_times_s=[0.0, 2.0, 4.0],
                    position_m=[y0, y0, y0 + direction * speed * 2.0],
                    position_interpolation="linear",
                )
                what = "receding" if direction > 0 else "approaching"
                name = f"{what} {speed * 1e3:g} mm/s, k_e {k_e:g}, F_d {f_d:g}"
                judge = moving_surface_judge(_bound_for(speed, k_e), 2.0, 4.0)
                cases.append(Case("moving surface", name, table, judge))
    return cases


def sine_cases() -> list[Case]:
    """A surface height that varies as a sine (a height error along a path), from t = 2 s."""
    cases = []
    waves = [(0.5e-3, 0.5), (0.3e-3, 1.0), (0.5e-3, 1.0), (0.35e-3, 2.0), (0.15e-3, 2.0)]
    for amp, freq in waves:
        peak_speed = 2 * math.pi * freq * amp
        for k_e in (1000.0, 7000.0, 3.0e4, 1.0e5, 3.0e5):
            for f_d in (3.0, 10.0, 30.0):
                if f_d / k_e > 0.012:
                    continue
                times = np.round(np.arange(0.0, 6.0005, 0.005), 4)
                y0 = 0.006
                y = np.where(times < 2.0, y0, y0 + amp * np.sin(2 * math.pi * freq * (times - 2.0)))
                table = _base(6.0, k_e, f_d)
                table["scenario"]["initial_position_m"] = y0 - 0.5e-3
                table["environment"].update(
                    position_times_s=times.tolist(),
                    position_m=y.round(9).tolist(),
                    position_interpolation="linear",
                )
                name = (
                    f"sine {amp * 1e3:g} mm {freq:g} Hz (peak {peak_speed * 1e3:.2g} mm/s), "
                    f"k_e {k_e:g}, F_d {f_d:g}"
                )
                judge = moving_surface_judge(_bound_for(peak_speed, k_e), 2.0, 6.0)
                cases.append(Case("moving surface (sine)", name, table, judge))
    return cases


# ---------------------------------------------------------------- lift-offs


def liftoff_cases() -> list[Case]:
    """Lift-offs of other lengths at other stiffnesses, back at other depths and setpoints."""
    cases = []
    lengths = [float(v) for v in os.environ.get("LEN", "0.03,0.2,1,5").split(",")]
    depths = [float(v) for v in os.environ.get("DEPTH", "0,0.0003,0.001,0.005").split(",")]
    f_list = [float(f) for f in os.environ.get("FD", "10").split(",")]
    for k_e in (2000.0, 3.0e4, 2.0e5):
        for length in lengths:
            for depth in depths:
                for f_d in f_list:
                    if (0.002 + depth) + f_d / k_e > 0.025:
                        continue
                    table, judge = lift_off_case(k_e, f_d, length, depth)
                    name = (
                        f"{length:g} s at k_e {k_e:g}, F_d {f_d:g}, back {depth * 1e3:g} mm deeper"
                    )
                    cases.append(Case("lift-off", name, table, judge))
    return cases


# ---------------------------------------------------------------- stiffness changes


def stiffness_cases() -> list[Case]:
    """10x / 100x changes from stiffnesses and setpoints not in the table (its builder)."""
    cases = []
    pairs = (
        [tuple(float(v) for v in p.split(">")) for p in os.environ["PAIRS"].split(",")]
        if os.environ.get("PAIRS")
        else [
            (700.0, 7000.0),
            (7000.0, 700.0),
            (2.0e4, 2.0e5),
            (2.0e5, 2.0e4),
            (3.0e5, 3.0e4),
            (3.0e4, 3.0e5),
            (1000.0, 1.0e4),
            (1.0e5, 1.0e4),
            (1.0e4, 1.0e5),
            (1000.0, 1.0e5),
            (1.0e5, 1000.0),
            (3.0e5, 3000.0),
            (700.0, 7.0e4),
            (2000.0, 2.0e5),
            (2.0e5, 2000.0),
            (3.0e3, 3.0e5),
            (5.0e4, 500.0),
        ]
    )
    f_list = [float(f) for f in os.environ.get("FD", "2,3,25").split(",")]
    for k_e, k_after in pairs:
        factor = k_after / k_e
        for f_d in f_list:
            if f_d / min(k_e, k_after) > 0.025:
                continue
            for ramp in (0.0, 0.05):
                table, judge = stiffness_change_case(k_e, k_after, f_d, ramp)
                name = f"{k_e:g} -> {k_after:g} (x{factor:g}), F_d {f_d:g}, over {ramp * 1e3:g} ms"
                cases.append(Case("stiffness change", name, table, judge))
    return cases


# ---------------------------------------------------------------- setpoints


def _step_judge(f0: float, f1: float, t0: float):
    def judge(tr: ForceTrace) -> list[Target]:
        t, f = tr.t_s, tr.f_contact_N
        w = t >= t0
        step = f1 - f0
        s = np.sign(step)
        r10 = t[w][np.argmax(s * f[w] >= s * (f0 + 0.1 * step))]
        r90 = t[w][np.argmax(s * f[w] >= s * (f0 + 0.9 * step))]
        beyond = float(np.max(s * (f[w] - f1)))
        return [
            Target("rise 10-90 % [s]", float(r90 - r10), 0.2),
            Target("overshoot [%]", max(0.0, beyond) / abs(step) * 100, 5.0),
            Target("settle ±0.5 N [s]", _settle(t, f, tr.f_desired_N, t0, 0.5), 1.0),
        ]

    return judge


def _track_judge(tr: ForceTrace) -> list[Target]:
    w = tr.t_s >= 2.0
    return [Target("max abs error [N]", float(np.max(np.abs(tr.force_error_N[w]))), 1.0)]


def setpoint_cases() -> list[Case]:
    """Steps, 20 N/s ramps and 1 Hz +-5 N sines at other stiffnesses and setpoints."""
    cases = []
    for k_e in (1000.0, 3000.0, 1.0e5, 3.0e5):
        for f0, f1 in (
            (10.0, 30.0),
            (2.0, 10.0),
            (30.0, 10.0),
            (5.0, 45.0),
            (45.0, 5.0),
            (3.0, 2.0),
        ):
            if max(f0, f1) / k_e > 0.025:
                continue
            table = _base(5.0, k_e, f0)
            table["setpoint"] = {"times_s": [0.0, 3.0], "force_N": [f0, f1]}
            cases.append(
                Case(
                    "setpoint step",
                    f"{f0:g} -> {f1:g} N, k_e {k_e:g}",
                    table,
                    _step_judge(f0, f1, 3.0),
                )
            )
        for f0, f1 in ((10.0, 30.0), (30.0, 10.0), (2.0, 22.0), (28.0, 48.0)):
            if max(f0, f1) / k_e > 0.025:
                continue
            ramp = _base(
                6.0, k_e, f0, controller={"force_limit_N": 60.0} if max(f0, f1) > 45 else {}
            )
            dur = abs(f1 - f0) / 20.0
            ramp["setpoint"] = {
                "times_s": [0.0, 2.0, 2.0 + dur, 4.0 + dur],
                "force_N": [f0, f0, f1, f1],
                "interpolation": "linear",
            }
            cases.append(
                Case("ramp 20 N/s", f"{f0:g} -> {f1:g} N, k_e {k_e:g}", ramp, _track_judge)
            )
        for mean, freq in ((15.0, 1.0), (7.0, 1.0), (40.0, 1.0), (15.0, 0.5)):
            if (mean + 5.0) / k_e > 0.025:
                continue
            times = np.round(np.arange(0.0, 6.001, 0.01), 3)
            sine = _base(6.0, k_e, mean)
            sine["setpoint"] = {
                "times_s": times.tolist(),
                "force_N": np.where(
                    times < 2.0, mean, mean + 5.0 * np.sin(2 * np.pi * freq * (times - 2.0))
                )
                .round(6)
                .tolist(),
                "interpolation": "linear",
            }
            cases.append(
                Case("sine ±5 N", f"{freq:g} Hz about {mean:g} N, k_e {k_e:g}", sine, _track_judge)
            )
    return cases


def graze_cases() -> list[Case]:
    """Re-contact deeper by a fraction of the held deflection F_d / k_e: a light first touch."""
    cases = []
    for k_e in (2000.0, 3.0e4, 2.0e5):
        for length in (0.03, 1.0):
            for frac in (0.3, 0.7, 0.9, 0.97, 1.0, 1.02):
                f_d = 10.0
                depth = frac * f_d / k_e
                table, judge = lift_off_case(k_e, f_d, length, depth)
                name = (
                    f"{length:g} s at k_e {k_e:g}, F_d {f_d:g}, back {depth * 1e3:.4g} mm deeper "
                    f"({frac:g} x F_d/k_e)"
                )
                cases.append(Case("lift-off (graze)", name, table, judge))
    return cases


def recede_map_cases() -> list[Case]:
    """Where a receding 2 mm/s surface is lost: light setpoints on stiff surfaces."""
    cases = []
    for k_e in (1.0e4, 1.5e4, 2.5e4, 3.0e4):
        for f_d in (2.0, 2.5, 3.0, 4.0):
            for speed in (0.001, 0.002):
                table = _base(5.0, k_e, f_d)
                y0 = 0.004
                table["scenario"]["initial_position_m"] = y0 - 0.5e-3
                table["environment"].update(
                    position_times_s=[0.0, 2.0, 4.0],
                    position_m=[y0, y0, y0 + speed * 2.0],
                    position_interpolation="linear",
                )
                name = f"receding {speed * 1e3:g} mm/s, k_e {k_e:g}, F_d {f_d:g}"
                cases.append(
                    Case("moving surface", name, table, moving_surface_judge(1.0, 2.0, 4.0))
                )
    return cases


def ramp_late_cases() -> list[Case]:
    """20 N/s ramps that start once the first contact has settled (at 3.5 s)."""
    cases = []
    for k_e in (1000.0, 3000.0, 1.0e5, 3.0e5):
        for f0, f1 in ((2.0, 22.0), (22.0, 2.0), (5.0, 25.0)):
            if max(f0, f1) / k_e > 0.025:
                continue
            ramp = _base(7.0, k_e, f0)
            dur = abs(f1 - f0) / 20.0
            ramp["setpoint"] = {
                "times_s": [0.0, 3.5, 3.5 + dur, 7.0],
                "force_N": [f0, f0, f1, f1],
                "interpolation": "linear",
            }

            def judge(tr: ForceTrace) -> list[Target]:
                w = tr.t_s >= 3.5
                err = float(np.max(np.abs(tr.force_error_N[w])))
                return [Target("max abs error [N]", err, 1.0)]

            cases.append(
                Case("ramp 20 N/s", f"{f0:g} -> {f1:g} N from 3.5 s, k_e {k_e:g}", ramp, judge)
            )
    return cases


def zero_cases() -> list[Case]:
    """F_d = 0 ("do not press": peak <= 1 N) at other stiffnesses and surface distances."""
    cases = []
    for k_e in (500.0, 1000.0, 1.0e4, 1.0e5, 2.0e5):
        for y_e in (0.0005, 0.002, 0.01):
            table = _base(3.0, k_e, 0.0)
            table["environment"]["position_m"] = y_e

            def judge(tr: ForceTrace) -> list[Target]:
                return [Target("peak [N]", float(np.max(tr.f_contact_N)), 1.0)]

            cases.append(Case("F_d = 0", f"k_e {k_e:g}, surface at {y_e * 1e3:g} mm", table, judge))
    return cases


def sensor_cases() -> list[Case]:
    """The 20 Hz low-pass and the 200 Hz sampling at other stiffnesses and setpoints."""
    cases = []
    for sensor in ({"cutoff_hz": 20.0}, {"sample_rate_hz": 200.0}, {"sample_rate_hz": 250.0}):
        for k_e in (1000.0, 1.0e4, 1.0e5, 2.0e5):
            for f_d in (2.0, 5.0, 30.0):
                if f_d / k_e > 0.025:
                    continue
                table = _base(4.0, k_e, f_d, sensor=sensor)

                def judge(tr: ForceTrace, f_d: float = f_d) -> list[Target]:
                    return _hold_targets(tr, f_d, _first_contact(tr), 4.0)[:2]

                key, value = next(iter(sensor.items()))
                cases.append(
                    Case("sensor", f"{key} {value:g}, k_e {k_e:g}, F_d {f_d:g}", table, judge)
                )
    return cases


FAMILIES = {
    "holds": hold_cases,
    "moving": moving_cases,
    "sine": sine_cases,
    "liftoff": liftoff_cases,
    "stiffness": stiffness_cases,
    "setpoint": setpoint_cases,
    "graze": graze_cases,
    "recede": recede_map_cases,
    "ramplate": ramp_late_cases,
    "zero": zero_cases,
    "sensor": sensor_cases,
}

if __name__ == "__main__":
    only = os.environ.get("ONLY", "")
    unknown = [family for family in sys.argv[1:] if family not in FAMILIES]
    if unknown or len(sys.argv) < 2:
        sys.exit(f"families: {', '.join(FAMILIES)} (got {', '.join(unknown) or 'none'})")
    for family in sys.argv[1:]:
        start = time.time()
        cases = [c for c in FAMILIES[family]() if only in c.name]
        print(
            f"# {family}: {len(cases)} cases x {len(PLANTS)} plants x {len(SEEDS)} seeds",
            flush=True,
        )
        run(cases, family)
        print(f"# {family} done in {time.time() - start:.0f} s", flush=True)
