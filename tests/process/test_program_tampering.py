"""check-program against tampered programs, injected names and fuzzed files.

Every tampered copy below is resealed (its sha256 recomputed, as a tamperer who knows the format
would), so that the check named in the test, not the checksum, has to catch it; one test shows
the checksum alone catches an unsealed edit. The run's trajectory.csv and force.csv lie beside
each program: the checks against the plan are on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import os
import random
import re
import sys
from pathlib import Path

import pytest

from process.cli import main as polishplan
from process.dialects import DIALECTS
from process.program_check import check_program
from robot_description import HybridRobot

if "program_fixtures" not in sys.modules:
    _spec = importlib.util.spec_from_file_location(
        "program_fixtures", Path(__file__).with_name("program_fixtures.py")
    )
    sys.modules["program_fixtures"] = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(sys.modules["program_fixtures"])
fx = sys.modules["program_fixtures"]
ROBOT = fx.ROBOT
FUZZ_CASES = int(os.environ.get("POLISHPLAN_FUZZ_CASES", "240"))


def _program(tmp_path: Path, dialect: str = "turbo", **settings) -> Path:
    return fx.export(tmp_path, *fx.planned("plate"), dialect=dialect, **settings)


def _insert(path: Path, before: str, new_lines: list[str], *, nth: int = 0) -> int:
    """Insert lines before the nth body line matching `before`; reseal; first new line's number."""
    lines = path.read_text().split("\n")
    hits = [i for i, line in enumerate(lines) if re.search(before, line)]
    i = hits[nth]
    path.write_text("\n".join(lines[:i] + new_lines + lines[i:]))
    fx.reseal(path)
    return i + 1


def _errors_at(result, line: int, *words: str) -> bool:
    return any(e.startswith(f"line {line}:") and all(w in e for w in words) for e in result.errors)


def _rejected(path: Path, code: int = 1) -> None:
    assert polishplan(["check-program", str(path)]) == code


def test_an_unsealed_edit_is_caught_by_the_sha256(tmp_path: Path) -> None:
    path = _program(tmp_path)
    fx.edit(path, r"^DWELL500$", "DWELL501", seal=False)
    result = check_program(path, ROBOT)
    assert any("sha256" in e and "edited after export" in e for e in result.errors)
    _rejected(path)


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_force_beyond_its_limit(tmp_path: Path, dialect: str) -> None:
    path = _program(tmp_path, dialect)
    line = fx.edit(path, r"^M500==10\.0000$", "M500==100.0000")
    result = check_program(path, ROBOT)
    assert _errors_at(result, line, "force setpoint 100 N outside [0, 50] N", "by 50 N")
    _rejected(path)


@pytest.mark.parametrize("replacement", ["M500==49.0000", "M500==9.9000", "M500==0.0000"])
def test_force_off_the_plan(tmp_path: Path, replacement: str) -> None:
    path = _program(tmp_path)
    fx.edit(path, r"^M500==10\.0000$", replacement)
    result = check_program(path, ROBOT)
    assert any("the plan 10 N here" in e for e in result.errors), result.errors
    _rejected(path)


def test_force_assignment_deleted(tmp_path: Path) -> None:
    path = _program(tmp_path)
    lines = path.read_text().split("\n")
    lines.remove("M500==10.0000")
    path.write_text("\n".join(lines))
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert any("force setpoint 0 N, the plan 10 N" in e for e in result.errors), result.errors
    _rejected(path)


def test_another_m_variable(tmp_path: Path) -> None:
    path = _program(tmp_path)
    line = fx.edit(path, r"^M500==10\.0000$", "M501==10.0000")
    assert _errors_at(check_program(path, ROBOT), line, "M501 is not the force variable M500")


def test_motors_swapped(tmp_path: Path) -> None:
    path = _program(tmp_path)
    line = fx.edit(path, r"^#1->1000U$", "#1->1000V")
    fx.edit(path, r"^#2->1000V$", "#2->1000U")
    result = check_program(path, ROBOT)
    assert _errors_at(result, line, "motor definition #1->1000V differs from the header")
    _rejected(path)


def test_scale_changed(tmp_path: Path) -> None:
    path = _program(tmp_path)
    line = fx.edit(path, r"^#4->100A$", "#4->1000A")
    assert _errors_at(check_program(path, ROBOT), line, "#4->1000A differs")


def test_header_map_that_contradicts_the_wiring(tmp_path: Path) -> None:
    path = _program(tmp_path)
    text = path.read_text().replace("U=leg1[mm] V=leg2[mm]", "U=leg2[mm] V=leg1[mm]")
    path.write_text(text)
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert any("header motor #1 drives axis U, but motor 1 is leg1" in e for e in result.errors)


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_coordinate_system_changed(tmp_path: Path, dialect: str) -> None:
    path = _program(tmp_path, dialect, mode="rotary")
    line = fx.edit(path, r"^&1 (DEFINE ROT|define rotary)", r"&2 \1")
    assert _errors_at(check_program(path, ROBOT), line, "coordinate system &2, the header says &1")
    _rejected(path)
    if dialect == "turbo":
        path = _program(tmp_path / "p", dialect)
        line = fx.edit(path, r"^&1$", "&2")
        assert _errors_at(check_program(path, ROBOT), line, "&2, the header says &1")


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_extra_linear_point_beyond_the_stroke(tmp_path: Path, dialect: str) -> None:
    path = _program(tmp_path, dialect)
    linear = "LINEAR TA200 TS50 TM3000" if dialect == "turbo" else "linear ta200 ts50 tm3000"
    first = _insert(
        path,
        r"^(M500==0\.0000)$",
        [linear, "U1200.0000 V1200.0000 W1200.0000 A0.00000 B0.00000"],
        nth=-1,
    )
    result = check_program(path, ROBOT)
    for leg in (1, 2, 3):
        assert _errors_at(result, first + 1, f"leg {leg} length 1.2 m exceeds its range")
    _rejected(path)


def test_linear_too_fast(tmp_path: Path) -> None:
    path = _program(tmp_path)
    line = fx.edit(path, r"^LINEAR TA200 TS50 TM3000$", "LINEAR TA200 TS50 TM3000")
    first = _insert(path, r"^M500==0\.0000$", ["LINEAR TA10 TS5 TM20", "U650.0000"], nth=-1)
    result = check_program(path, ROBOT)
    assert _errors_at(result, first + 1, "LINEAR move: leg 1 speed", "exceeds its limit")
    assert line > 0


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_dwell_in_contact(tmp_path: Path, dialect: str) -> None:
    path = _program(tmp_path, dialect)
    dwell = "DWELL10000" if dialect == "turbo" else "dwell10000"
    moves = [n for n, line in fx.body_lines(path.read_text()) if ":" in line]
    lines = path.read_text().split("\n")
    at = moves[len(moves) // 2]  # mid-polish
    path.write_text("\n".join([*lines[:at], dwell, *lines[at:]]))
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert _errors_at(result, at + 1, "DWELL 10000 ms while the force setpoint is 10 N")
    assert any("the plan" in e and "lasts" in e for e in result.errors)  # the timeline too
    _rejected(path)


def test_rapid_is_refused(tmp_path: Path) -> None:
    path = _program(tmp_path)
    first = _insert(path, r"^M500==0\.0000$", ["RAPID", "U700.0000"], nth=-1)
    assert _errors_at(check_program(path, ROBOT), first, "RAPID moves at the motors' jog speeds")


def test_segment_retimed(tmp_path: Path) -> None:
    path = _program(tmp_path)
    line = fx.edit(path, r"^PVT(\d{3,4})$", "PVT50", nth=3)
    result = check_program(path, ROBOT)
    assert not result.valid and not result.syntax_error
    assert any(
        re.match(r"line (\d+):", e) and int(re.match(r"line (\d+)", e).group(1)) >= line
        for e in result.errors
    )


def test_move_deleted(tmp_path: Path) -> None:
    path = _program(tmp_path)
    moves = [n for n, line in fx.body_lines(path.read_text()) if ":" in line]
    lines = path.read_text().split("\n")
    del lines[moves[20] - 1]
    path.write_text("\n".join(lines))
    fx.reseal(path)
    assert not check_program(path, ROBOT).valid
    _rejected(path)


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_injected_program_after_the_last_close(tmp_path: Path, dialect: str) -> None:
    path = _program(tmp_path, dialect)
    block = (
        ["OPEN PROG 7", "CLEAR", "ABS", "LINEAR TA200 TS50 TM3000"]
        if dialect == "turbo"
        else ["open prog 7", "abs", "linear ta200 ts50 tm3000"]
    )
    block += ["U1200.0000 V1200.0000 W1200.0000 A0.00000 B0.00000", "CLOSE"]
    text = path.read_text() + "\n".join(block) + "\n"
    path.write_text(text)
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert any(
        "the header lists programs [101], the body opens [101, 7]" in e for e in result.errors
    )
    assert any("leg 1 length 1.2 m exceeds" in e for e in result.errors)
    _rejected(path)


def test_power_program_with_setup_lines(tmp_path: Path) -> None:
    path = _program(tmp_path, "power")
    line = _insert(path, r"^open prog 101$", ["#1->1000V"])
    result = check_program(path, ROBOT)
    assert result.syntax_error and result.errors[0].startswith(f"line {line}:")
    assert "belong to the Power PMAC project" in result.errors[0]
    _rejected(path, 2)


def test_rotary_buffer_too_small(tmp_path: Path) -> None:
    path = _program(tmp_path, mode="rotary")
    line = fx.edit(path, r"^&1 DEFINE ROT \d+$", "&1 DEFINE ROT 100")
    assert _errors_at(check_program(path, ROBOT), line, "rotary buffer of 100 words is short")


def test_checked_against_another_robot(tmp_path: Path) -> None:
    path = _program(tmp_path)
    other = HybridRobot(dataclasses.replace(ROBOT.geometry, name="other"))
    result = check_program(path, other)
    assert any('exported for robot "hybrid5", checked against "other"' in e for e in result.errors)


# ---- injection ------------------------------------------------------------------------------
HOSTILE_NAMES = [
    "inj\nCLOSE\nOPEN PROG 7\nLINEAR TM100\nU1200 V1200 W1200 A0 B0\nCLOSE",
    "cr\rM500==45",
    "sep\u2028CLOSE\u2029OPEN PROG 9\x85DWELL9\x1cM500==45\x0bI130=0\x0cX",
    'quote" ; // /* */ $^$ \\ \t\x00 end',
    "</title><script>alert(1)</script>",
]


HOSTILE_ROBOT = HybridRobot(dataclasses.replace(ROBOT.geometry, name="r\nI130=0\rCLOSE\u2028X"))


@pytest.mark.parametrize("dialect", ["turbo", "power"])
@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_hostile_names_stay_inside_one_comment(tmp_path: Path, dialect: str, name: str) -> None:
    trajectory, force = fx.short()
    robot = HOSTILE_ROBOT
    path = fx.export(tmp_path, trajectory, force, job_name=name, robot=robot, dialect=dialect)
    text = path.read_bytes().decode("ascii")  # ASCII only
    assert re.fullmatch(r"[\x20-\x7e\n]*", text)
    lines = text.split("\n")
    comment = ";" if dialect == "turbo" else "//"
    job = [line for line in lines if line.startswith(f"{comment} job: ")]
    assert len(job) == 1 and job[0].endswith('"')
    body = [line for _, line in fx.body_lines(text)]
    assert not any(re.match(r"(?i)(I\d|OPEN PROG 7|OPEN PROG 9|M500==45)", line) for line in body)
    assert len([line for line in body if re.match(r"(?i)open prog", line)]) == 1
    assert check_program(path, robot).valid


@pytest.mark.parametrize("character", ["\r", "\x00", "\u2028", "\x85", "\t", "é"])
def test_a_file_with_a_stray_character_is_unparsable(tmp_path: Path, character: str) -> None:
    path = fx.export(tmp_path, *fx.short())
    line = fx.edit(path, r"^(ABS)$", rf"\1{character}M500==45")
    result = check_program(path, ROBOT)
    assert result.syntax_error and result.errors[0].startswith(f"line {line}: character U+")
    _rejected(path, 2)


# ---- fuzz -----------------------------------------------------------------------------------
def _mutate(rng: random.Random, lines: list[str]) -> tuple[list[str], str]:
    lines = list(lines)
    kind = rng.choice(["delete", "duplicate", "swap", "digit", "token", "bytes", "truncate"])
    i = rng.randrange(len(lines))
    if kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "swap":
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "digit":
        digits = [k for k, ch in enumerate(lines[i]) if ch.isdigit()]
        if digits:
            k = rng.choice(digits)
            lines[i] = lines[i][:k] + str(rng.randrange(10)) + lines[i][k + 1 :]
    elif kind == "token":
        token = rng.choice(
            ["CLOSE", "OPEN PROG 5", "RAPID", "INC", "PVT0", "PVT-5", "DWELL-1", "M500==",
             "#6->10X", "&0", "U", "U1:2:3", "GOTO 5", "1E5", ".5", "open rotary", "M5==1"]
        )  # fmt: skip
        lines.insert(i, token)
    elif kind == "bytes":
        k = rng.randrange(len(lines[i]) + 1)
        junk = "".join(rng.choice("\r\x00\t\u2028;/*:-.#&\\é ") for _ in range(rng.randint(1, 4)))
        lines[i] = lines[i][:k] + junk + lines[i][k:]
    else:
        lines = lines[: rng.randrange(len(lines))]
    return lines, kind


@pytest.mark.parametrize("dialect", ["turbo", "power"])
def test_fuzzed_programs_never_crash_and_edits_never_pass(tmp_path: Path, dialect: str) -> None:
    path = fx.export(tmp_path, *fx.short(), dialect=dialect)
    original = path.read_text().split("\n")[:-1]
    rng = random.Random(1234 if dialect == "turbo" else 5678)
    read = DIALECTS[dialect].read
    runs = [(kind, args) for _, kind, args in read(original)]
    passed_after_edit = []
    for case in range(FUZZ_CASES // 2):
        lines, kind = _mutate(rng, original)
        path.write_text("\n".join(lines) + "\n")
        sealed = case % 2 == 1
        if sealed:
            with contextlib.suppress(StopIteration):  # the sha line itself mutated away
                fx.reseal(path)
        result = check_program(path, ROBOT)  # never raises
        assert result.errors or result.valid
        assert not result.syntax_error or result.errors
        if lines != original and not sealed:
            assert not result.valid, (case, kind)
        if sealed and result.valid and lines != original:
            passed_after_edit.append(kind)
            # Inserted bytes or tokens pass only where the controller runs the same statements
            # (a character inside a comment, a Power statement's closing ";").
            if kind in ("bytes", "token"):
                mutated = read(fx.read(path).split("\n")[:-1])
                assert [(k, a) for _, k, a in mutated] == runs, (case, kind)
    assert len(passed_after_edit) < FUZZ_CASES // 8, passed_after_edit


@pytest.mark.parametrize("seed", range(6))
def test_a_shifted_position_is_always_caught(tmp_path: Path, seed: int) -> None:
    rng = random.Random(seed)
    path = fx.export(tmp_path, *fx.short(), dialect=rng.choice(["turbo", "power"]))
    moves = [n for n, line in fx.body_lines(path.read_text()) if ":" in line]
    lines = path.read_text().split("\n")
    k = rng.choice(moves) - 1
    axis = rng.choice("UVW")
    shift = rng.uniform(1.0, 50.0) * rng.choice([-1, 1])  # mm
    lines[k] = re.sub(
        rf"{axis}(-?\d+\.\d+)", lambda m: f"{axis}{float(m.group(1)) + shift:.4f}", lines[k]
    )
    path.write_text("\n".join(lines))
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert not result.valid
    assert any(
        e.startswith((f"line {k + 1}:", f"line {k + 2}:", f"line {k + 3}:")) for e in result.errors
    )


@pytest.mark.parametrize(
    ("pattern", "replacement"),
    [
        (r"^U\d+\.\d+:", "U" + "9" * 400 + ".0:"),  # a position that is infinite as a float
        (r"^(U[\d.]+):[\d.]+", r"\1:" + "9" * 30),
        (r"^M500==10\.0000$", "M500==" + "9" * 400),
        (r"^DWELL500$", "DWELL" + "9" * 12),
        (r"^#1->1000U$", "#1->" + "9" * 20 + "U"),
    ],
)
def test_numbers_out_of_range_are_unparsable(
    tmp_path: Path, pattern: str, replacement: str
) -> None:
    path = fx.export(tmp_path, *fx.short())
    line = fx.edit(path, pattern, replacement)
    result = check_program(path, ROBOT)
    assert result.syntax_error and result.errors[0].startswith(f"line {line}: number 9")
    _rejected(path, 2)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("force limit: 50 N", "force limit: -5 N", "'force limit' -5.0 N: must be in (0, 1e4]"),
        ("tolerance: 0.00002 m", "tolerance: 0 m", "tolerance 0.0 m: must be in (0, 0.01]"),
        ("U=leg1[mm]", "U=leg1[deg]", "leg1 must be in mm"),
        ("force variable: M500", "force variable: Mx", "expected a number"),
    ],
)
def test_a_bad_header_is_unparsable(tmp_path: Path, old: str, new: str, message: str) -> None:
    path = fx.export(tmp_path, *fx.short())
    fx.write(path, fx.read(path).replace(old, new))
    fx.reseal(path)
    result = check_program(path, ROBOT)
    assert result.syntax_error and message in result.errors[0], result.errors
    _rejected(path, 2)


def test_a_pvt_point_no_pose_reaches_is_a_limit_failure_not_a_crash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Leg lengths the forward kinematics cannot solve: the check stops there, and the CLI's
    # summary, which has no range usage to show, must still print the error (was
    # "max() arg is an empty sequence", exit 2).
    path = _program(tmp_path)
    lines = path.read_text().split("\n")
    i = [k for k, line in enumerate(lines) if line.startswith("U")][3]
    lines[i] = re.sub(r"^U[0-9.]+", "U2000.0000", lines[i])
    path.write_text("\n".join(lines))
    fx.reseal(path)
    assert polishplan(["check-program", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"lines {i + 1}-" in err or "leg lengths no pose has" in err, err
    assert "error:" not in err, err
