"""Issue 10's contact situations, on the linear and the nonlinear cylinder, from scenario files.

Each test writes the scenario files of one situation (`force_control.situations`), loads them as
`polishplan force` does, simulates them with five noise seeds (0.1 N rms) and compares the worst
figure of each target with its bound. The targets the controller does not meet are listed below
with the figure measured when this file was written: the test fails if one of them starts to
pass (update the list and the README) as much as if another target fails.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from force_control import load_scenario
from force_control.situations import (
    Case,
    Target,
    build_cases,
    build_scenario,
    build_scenario_table,
    format_toml,
    free_mass_peak_N,
)

SEEDS = (0, 1, 2, 3, 4)
PLANTS = ("stated", "nonlinear")
SITUATIONS = sorted({case.situation for case in build_cases()})

# (situation, case, target) the controller misses, per plant: the worst of SEEDS when written.
KNOWN_FAILURES: dict[str, dict[tuple[str, str, str], float]] = {
    "stated": {
        ("hold", "k_e 300000, F_d 2, k0 200", "overshoot [%]"): 6.62,
        ("hold", "k_e 300000, F_d 2, k0 300000", "overshoot [%]"): 6.15,
        ("hold", "k_e 300000, F_d 2, k0 1e+06", "overshoot [%]"): 6.23,
        ("stiffness ramp", "20000 -> 3000 N/m over 2 s, F_d 10", "max abs error after [N]"): 1.39,
        ("stiffness ramp", "30000 -> 3000 N/m over 2 s, F_d 10", "max abs error after [N]"): 2.34,
        ("stiffness ramp", "100000 -> 10000 N/m over 2 s, F_d 10", "max abs error after [N]"): 2.28,
        (
            "stiffness ramp",
            "10000 -> 100000 N/m over 2 s, F_d 25",
            "max abs error while it changes [N]",
        ): 2.6,
        (
            "stiffness ramp",
            "100000 -> 10000 N/m over 2 s, F_d 25",
            "max abs error while it changes [N]",
        ): 4.22,
        ("stiffness ramp", "100000 -> 10000 N/m over 2 s, F_d 25", "max abs error after [N]"): 1.29,
        ("moving surface", "receding 5 mm/s, k_e 30000, F_d 2", "max abs error [N]"): 2.51,
    },
    "nonlinear": {
        ("stiffness change", "x10 at k_e 1000, F_d 4, over 50 ms", "settle ±0.5 N [s]"): 0.614,
        ("stiffness change", "x10 at k_e 30000, F_d 10, over 0 ms", "settle ±0.5 N [s]"): 0.511,
        ("stiffness ramp", "20000 -> 3000 N/m over 2 s, F_d 10", "max abs error after [N]"): 1.6,
        ("stiffness ramp", "30000 -> 3000 N/m over 2 s, F_d 10", "max abs error after [N]"): 2.4,
        (
            "stiffness ramp",
            "100000 -> 10000 N/m over 2 s, F_d 10",
            "max abs error while it changes [N]",
        ): 2.2,
        ("stiffness ramp", "100000 -> 10000 N/m over 2 s, F_d 10", "max abs error after [N]"): 2.07,
        (
            "stiffness ramp",
            "10000 -> 100000 N/m over 2 s, F_d 25",
            "max abs error while it changes [N]",
        ): 2.96,
        (
            "stiffness ramp",
            "100000 -> 10000 N/m over 2 s, F_d 25",
            "max abs error while it changes [N]",
        ): 5.11,
        ("stiffness ramp", "100000 -> 10000 N/m over 2 s, F_d 25", "max abs error after [N]"): 1.92,
    },
}


def _worst(case: Case, plant: str, directory: Path) -> list[Target]:
    worst: dict[str, Target] = {}
    for seed in SEEDS:
        path = directory / f"{len(list(directory.iterdir()))}.toml"
        path.write_text(format_toml(build_scenario_table(case, plant, seed)))
        for target in case.judge(load_scenario(path).simulate()):
            old = worst.get(target.name)
            if old is None or (target.value > old.value) == target.upper:
                worst[target.name] = target
    return list(worst.values())


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("situation", SITUATIONS)
def test_situation_meets_its_targets(situation: str, plant: str, tmp_path: Path) -> None:
    failing = {}
    for case in (c for c in build_cases() if c.situation == situation):
        for target in _worst(case, plant, tmp_path):
            if not target.met:
                failing[(situation, case.name, target.name)] = target.value
    known = {key: value for key, value in KNOWN_FAILURES[plant].items() if key[0] == situation}
    unexpected = {key: value for key, value in failing.items() if key not in known}
    now_met = sorted(set(known) - set(failing))
    assert not unexpected, f"targets missed: {unexpected}"
    assert not now_met, f"targets now met (update KNOWN_FAILURES and the README): {now_met}"


def test_free_mass_bound_has_the_closed_form_of_an_instant_change() -> None:
    # At once: the compression cannot change in no time, so the peak is k_after y(0).
    assert free_mass_peak_N(3000.0, 3.0e5, 0.0, 4.0) == pytest.approx(400.0, rel=1e-9)
    # A softening at once: the force only falls from its value before.
    assert free_mass_peak_N(3.0e4, 3000.0, 0.0, 10.0) == pytest.approx(10.0, rel=1e-9)


def test_free_mass_bound_agrees_with_an_independent_integration() -> None:
    # Semi-implicit Euler at 0.1 us of the same free mass, 3000 -> 3e5 N/m over 50 ms, 10 N.
    mass, y, v, peak, dt = 2.4, 10.0 / 3000.0, 0.0, 0.0, 1.0e-7
    for i in range(int(0.08 / dt)):
        k = 3000.0 + (3.0e5 - 3000.0) * min(i * dt / 0.05, 1.0)
        v -= k * max(y, 0.0) / mass * dt
        y += v * dt
        peak = max(peak, k * max(y, 0.0))
    assert free_mass_peak_N(3000.0, 3.0e5, 0.05, 10.0) == pytest.approx(peak, rel=2e-3)
    assert peak > 50.0  # so no command keeps this stiffening under a 50 N limit


def test_a_free_mass_vented_a_sample_late_agrees_with_an_independent_integration() -> None:
    # The same, pressed with 25 N for the first 1 ms: 10^4 -> 10^5 N/m over 50 ms.
    mass, y, v, peak, dt = 2.4, 25.0 / 1.0e4, 0.0, 0.0, 1.0e-7
    for i in range(int(0.08 / dt)):
        k = 1.0e4 + (1.0e5 - 1.0e4) * min(i * dt / 0.05, 1.0)
        v += ((25.0 if i * dt < 1.0e-3 else 0.0) - k * max(y, 0.0)) / mass * dt
        y += v * dt
        peak = max(peak, k * max(y, 0.0))
    assert free_mass_peak_N(1.0e4, 1.0e5, 0.05, 25.0, blind_s=1.0e-3) == pytest.approx(
        peak, rel=2e-3
    )
    # Vented at the ramp's start it would stay under a 50 N limit; a sample late it cannot.
    assert free_mass_peak_N(1.0e4, 1.0e5, 0.05, 25.0) < 50.0 < peak


def test_a_stiffening_is_judged_by_the_limit_exactly_when_a_free_mass_stays_under_it() -> None:
    judged = {}
    for case in (c for c in build_cases() if c.situation == "stiffness change"):
        environment = case.table["environment"]
        k, times = environment["stiffness_N_per_m"], environment["stiffness_times_s"]
        ramp = times[2] - times[1] if len(times) == 3 else 0.0
        f_d = case.table["setpoint"]["force_N"]
        bound = free_mass_peak_N(k[0], k[-1], ramp, f_d, blind_s=1.0e-3)  # a 1 kHz sensor
        names = {t.name for t in case.judge(build_scenario(case, "stated", 0).simulate())}
        assert ("peak [N]" in names) == (bound <= 50.0), case.name
        assert ("back under the limit [s]" in names) == (bound > 50.0), case.name
        judged[case.name] = "peak [N]" in names
    assert not judged["x100 at k_e 3000, F_d 10, over 50 ms"]  # 128 N for a free mass
    assert judged["x10 at k_e 30000, F_d 10, over 50 ms"]  # 15 N for a free mass
