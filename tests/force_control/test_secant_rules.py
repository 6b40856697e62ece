"""The supervisor's secant stiffness re-measured in contact, on the `observe_contact` kernel.

Checked sample by sample; the situations they are for (a surface approaching at 2 mm/s, whose
force rise with the piston nearly still read k_max; one receding, read as a softer surface) are
in test_situations.py.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from force_control import ControllerConfig, ForceController
from force_control import _supervisor as sup

InContact = Callable[..., tuple[np.ndarray, np.ndarray, float]]  # the conftest's fixture


def _secant_after_rise(in_contact: InContact, k_s: float, rise_N: float, travel_m: float) -> float:
    """The secant after the force rose by rise_N over 10 samples as the piston went travel_m
    deeper [N/m]."""
    ps, ss, y = in_contact(k_s)
    for i in range(1, 11):
        sup.observe_contact(ps, ss, 10.0 + rise_N * i / 10, y + travel_m * i / 10)
    return float(ss[sup.S_K_SECANT])


def test_a_re_measured_secant_moves_by_at_most_its_ratio(in_contact: InContact) -> None:
    # 3 N over 1 um (a surface that rose under a nearly still piston): the plain secant is
    # 3e6, clamped to the range's 3e5; limited, it is 3 times the last.
    k_s = _secant_after_rise(in_contact, 3.0e4, 3.0, 1.0e-6)
    np.testing.assert_allclose(k_s, sup.SECANT_RATIO * 3.0e4)
    assert k_s < ForceController(ControllerConfig()).parameters[3][sup.P_K_HIGH]
    # Softer by more than the ratio (3 N over 1 mm: 3000 N/m): a third of the last.
    np.testing.assert_allclose(
        _secant_after_rise(in_contact, 3.0e4, 3.0, 1.0e-3), 3.0e4 / sup.SECANT_RATIO
    )
    # Within the ratio the measurement is taken as it is.
    np.testing.assert_allclose(_secant_after_rise(in_contact, 3.0e4, 3.0, 50.0e-6), 6.0e4)


def test_the_first_secant_of_a_contact_is_not_limited(in_contact: InContact) -> None:
    ps, ss, y = in_contact(3.0e4)
    ss[sup.S_SECANT_SET] = 0.0  # not measured yet in this contact (as after an onset)
    for i in range(1, 11):
        sup.observe_contact(ps, ss, 10.0 + 0.1 * i, y + 0.2e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], ps[sup.P_K_HIGH])  # 1 N / 2 um, clamped


def test_a_surface_that_reads_softer_sets_the_secant_at_most_its_ratio_softer(
    in_contact: InContact,
) -> None:
    # The force falls 2.1 N while the piston goes 7 um deeper (a receding surface, or a softer
    # one): at most the default (3000 N/m), but at most 3 times softer.
    ps, ss, y = in_contact(3.0e4)
    for i in range(1, 8):
        sup.observe_contact(ps, ss, 10.0 - 0.3 * i, y + 1.0e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], 3.0e4 / sup.SECANT_RATIO)
    assert ps[sup.P_K_START] < 3.0e4 / sup.SECANT_RATIO  # the rule, not the default, binds
    # The next re-measure is limited too: 2.5 N over 1 um (the surface came back up under
    # the piston) reads 3 times the last, not the range's 3e5 a fresh measurement would.
    f, y = 10.0 - 0.3 * 7, y + 7.0e-6
    for i in range(1, 11):
        sup.observe_contact(ps, ss, f + 0.25 * i, y + 0.1e-6 * i)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], 3.0e4)


DT_S = 1.0e-3
K_E = 3.0e4  # [N/m]


def _tracked(ps: np.ndarray, ss: np.ndarray, samples: list[tuple[float, float]]) -> None:
    """Feed (force [N], piston [m]) samples to observe_contact, one per controller sample."""
    for f, y in samples:
        sup.observe_contact(ps, ss, f, y)


def _wobble(
    n: int, start: int, y_e0: float, speed: float, rng: np.random.Generator, swing: float
) -> list:
    """A piston pressing 10 N into a 3e4 N/m surface that moves at `speed` [m/s] from y_e0,
    followed with a 20 ms lag and swinging by `swing` [m] at 17 Hz by itself (the loop's
    ringing), force noise 0.1 N: (force [N], piston [m]) per sample."""
    samples = []
    lag = speed * 0.02  # how far the piston's mean trails the surface [m]
    for i in range(start, start + n):
        y_e = y_e0 + speed * (i - start) * DT_S
        lag += DT_S / 0.02 * (speed * 0.02 - lag)
        y = y_e - lag + 10.0 / K_E + swing * np.sin(2.0 * np.pi * 17.0 * i * DT_S)
        samples.append((K_E * (y - y_e) + 0.1 * rng.standard_normal(), y))
    return samples


def test_the_tracker_learns_the_stiffness_from_the_piston_s_own_motion(
    in_contact: InContact,
) -> None:
    # A still surface under a piston that swings 20 um by itself: the tracker knows k (within
    # TRACK_SHARE) and is right within 15 %.
    ps, ss, y = in_contact(K_E)
    _tracked(ps, ss, _wobble(600, 0, y - 10.0 / K_E, 0.0, np.random.default_rng(1), 20.0e-6))
    np.testing.assert_allclose(sup.tracked_stiffness(ss), K_E, rtol=0.15)


def test_the_tracker_learns_nothing_from_a_piston_that_stands(in_contact: InContact) -> None:
    # The piston still (its moves in answer to the noise are below TRACK_MOTION_M_S): the
    # tracker never knows k, so it bounds nothing.
    ps, ss, y = in_contact(K_E)
    rng = np.random.default_rng(3)
    _tracked(ps, ss, [(10.0 + 0.1 * rng.standard_normal(), y) for _ in range(2000)])
    assert sup.tracked_stiffness(ss) < 0.0


def test_a_receding_surface_known_to_the_tracker_is_not_read_as_softer(
    in_contact: InContact,
) -> None:
    # The force falls 3 N over 60 ms while the surface recedes at 5 mm/s and the piston
    # follows, deeper (the old rule: the default or 3x softer, 1e4 N/m: the loop's gain 3x too
    # high, a 17 Hz ringing). The tracker, which learned k from the piston's own swing, bounds
    # the reading at its value less two standard deviations.
    ps, ss, y = in_contact(K_E)
    rng = np.random.default_rng(2)
    y_e0 = y - 10.0 / K_E
    _tracked(ps, ss, _wobble(600, 0, y_e0, 0.005, rng, 20.0e-6))
    assert sup.tracked_stiffness(ss) > 0.0  # known
    y_e = y_e0 + 0.005 * 600 * DT_S
    y = ss[sup.S_Y_LAST]
    ss[sup.S_Y_ONSET], ss[sup.S_F_ONSET] = y, 10.0  # a window from here
    for i in range(60):
        y_e += 0.005 * DT_S
        f = 10.0 - 3.0 * (i + 1) / 60
        y = y_e + f / K_E + 20.0e-6 * np.sin(2.0 * np.pi * 17.0 * (600 + i) * DT_S)
        sup.observe_contact(ps, ss, f + 0.1 * rng.standard_normal(), y)
    assert y > ss[sup.S_Y_BEFORE] - 60 * 0.005 * DT_S  # the piston went deeper: "softer"
    # bounded by the tracker (here 0.46 K_E), not the rule's K_E / 3
    assert ss[sup.S_K_SECANT] >= 0.4 * K_E


def test_a_force_that_falls_at_once_with_the_piston_still_is_a_softer_surface(
    in_contact: InContact,
) -> None:
    # A x0.1 drop: the force falls 10 -> 1 N in a sample while the piston, seen 0.5 um back
    # (noise), does not move by itself. The plain window reads 9 N over -0.5 um: stiffer
    # (3x, the ratio); it is a softer surface: the default, at most 3x softer.
    ps, ss, y = in_contact(K_E)
    _tracked(ps, ss, [(10.0, y)] * 200)
    sup.observe_contact(ps, ss, 1.0, y - 0.5e-6)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], K_E / sup.SECANT_RATIO)


def test_a_window_kept_open_through_a_hold_restarts_without_a_value(in_contact: InContact) -> None:
    # A window opened in a hold (10 N) while the piston crept 5 um deeper over 1.5 s; then a
    # surface approaches: the force rises 2.1 N in 30 ms as the piston is pushed 15 um back,
    # still deeper than where the window began. Read over the whole window: 2.1 N / 5 um,
    # 3x stiffer (the ratio); restarted after SECANT_WINDOW_S, it reads the force rising
    # while the piston goes back, which is no stiffness.
    ps, ss, y = in_contact(K_E)
    creep = [(10.0, y + 20.0e-6 * i / 1500) for i in range(1, 1501)]
    _tracked(ps, ss, creep)
    y_deep = y + 20.0e-6
    _tracked(ps, ss, [(10.0 + 0.07 * i, y_deep - 0.5e-6 * i) for i in range(1, 31)])
    assert 1500 * DT_S > sup.SECANT_WINDOW_S
    np.testing.assert_allclose(ss[sup.S_K_SECANT], K_E)


def test_a_force_that_rises_at_once_with_the_piston_pushed_back_is_a_stiffer_surface(
    in_contact: InContact,
) -> None:
    # A stiffening under the pad: the force jumps 4 -> 9 N in a sample while the piston, still
    # until then, is pushed 1 um back. No window from the hold is left to read it from (the
    # window restarts every SECANT_WINDOW_S); the jump reads the ratio stiffer at once.
    ps, ss, y = in_contact(3000.0)
    _tracked(ps, ss, [(4.0, y)] * 400)
    sup.observe_contact(ps, ss, 9.0, y - 1.0e-6)
    np.testing.assert_allclose(ss[sup.S_K_SECANT], 3000.0 * sup.SECANT_RATIO)


def _secant_after_retreat(
    in_contact: InContact, fall_N: float, travel_m: float, f_d: float
) -> float:
    """The secant (3e4 N/m) after the force fell by fall_N over 10 samples as the piston
    retreated travel_m, under a setpoint f_d [N] (the force starts at 10 N)."""
    ps, ss, y = in_contact(3.0e4)
    for i in range(1, 11):
        ss[sup.S_F_D] = f_d  # as supervise_reference leaves it each sample
        sup.observe_contact(ps, ss, 10.0 - fall_N * i / 10, y - travel_m * i / 10)
    return float(ss[sup.S_K_SECANT])


def test_a_retreat_reads_the_secant_softer_only_under_the_setpoint(in_contact: InContact) -> None:
    # The force falls 10 -> 7.9 N while the piston retreats 200 um (a surface that stiffens
    # or approaches follows the piston up): 10500 N/m, 3x softer than the secant. From over
    # the setpoint (F_d 8.5) the secant holds; a retreat that goes on with the force more
    # than RETREAT_UNDER_N under it (F_d 10) is read as it is.
    np.testing.assert_allclose(_secant_after_retreat(in_contact, 2.1, 200.0e-6, 8.5), 3.0e4)
    np.testing.assert_allclose(_secant_after_retreat(in_contact, 2.1, 200.0e-6, 10.0), 1.05e4)
    # Stiffer over a retreat (2.1 N over 50 um, 42000 N/m) is taken as it is.
    np.testing.assert_allclose(_secant_after_retreat(in_contact, 2.1, 50.0e-6, 8.5), 4.2e4)
