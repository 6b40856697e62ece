"""The CLI's last resort, input files, resource budgets, injection into names (issue 15)."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import signal
import time
from pathlib import Path

import pytest

from process import cli, interrupts
from process.cli_guard import guarded
from process.resources import estimate_job, parse_memory

_spec = importlib.util.spec_from_file_location(
    "reliability_tools", Path(__file__).with_name("reliability_tools.py")
)
tools = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tools)

ROOT = tools.ROOT
PLATE = (ROOT / "examples" / "aluminium_plate.toml").read_text()
MIRROR = (ROOT / "examples" / "concave_mirror.toml").read_text()


def _job(tmp_path: Path, text: str, name: str = "job.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _replace(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"(?m)^{re.escape(key)}\s*=.*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


# --- the last resort -------------------------------------------------------------------------


def _explode(_args: object) -> int:
    raise KeyError("an internal bug 123")


def test_an_internal_error_is_one_line_exit_1_and_no_traceback(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(cli, "_command_check_program", _explode)
    code = cli.main(["check-program", str(tmp_path / "p.pmc")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "a bug in polishplan" in err and "KeyError" in err and "--debug" in err
    assert list(tmp_path.iterdir()) == []  # no log without --debug


def test_with_debug_the_traceback_goes_to_a_log_beside_the_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(cli, "_command_force", _explode)
    out = tmp_path / "runs" / "out"
    code = cli.main(["force", "x.toml", "--out", str(out), "--debug"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "Traceback" not in err
    logs = list((tmp_path / "runs").glob("polishplan-debug-*.log"))
    assert len(logs) == 1 and str(logs[0]) in err
    text = logs[0].read_text()
    assert "Traceback" in text and "an internal bug 123" in text and "_explode" in text
    assert not out.exists()  # the log never goes into the output folder


def test_an_interrupt_something_swallowed_still_ends_the_run(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """trimesh catches BaseException around its optional imports: a Ctrl-C there was lost
    and the run went on to land. Here it is recorded, and the run exits 130 regardless."""

    @guarded
    def swallowing_main(_argv: object) -> int:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            # Wait until the handler has run (it runs between bytecodes of this thread).
            assert tools.wait_until(lambda: interrupts.received() is not None, 10.0)
        except BaseException:  # what trimesh does
            pass
        return 0

    assert swallowing_main(["run"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted by SIGINT" in err


def test_the_handlers_are_put_back(capsys: pytest.CaptureFixture[str]) -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert guarded(lambda _argv: 0)(["run"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_a_port_out_of_range_is_bad_input(tmp_path: Path) -> None:
    code, stderr = tools.run_cli("view", str(tmp_path), "--port", "70000")
    assert code == 2 and "must be a TCP port in [1, 65535]" in stderr[-1]
    assert "Traceback" not in "\n".join(stderr)


# --- input files -----------------------------------------------------------------------------


def test_a_device_as_the_job_is_refused_before_reading(tmp_path: Path) -> None:
    code, stderr = tools.run_cli("run", "/dev/zero", "--out", str(tmp_path / "out"))
    assert code == 2 and len(stderr) == 1 and "not a regular file" in stderr[0]
    assert list(tmp_path.iterdir()) == []


def test_a_fifo_as_the_scenario_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    # Nobody writes the FIFO: opening it to read would block for ever (the test would time out).
    code, stderr = tools.run_cli("force", str(fifo), "--out", str(tmp_path / "out"))
    assert code == 2 and len(stderr) == 1 and "not a regular file" in stderr[0]


def test_a_folder_or_a_huge_file_as_the_job_is_refused(tmp_path: Path) -> None:
    huge = tmp_path / "huge.toml"
    huge.write_text('[job]\nname = "' + "x" * (5 * 2**20) + '"\n')
    for job, message in ((tmp_path, "a folder"), (huge, "may be at most 4 MiB")):
        code, stderr = tools.run_cli("run", str(job), "--out", str(tmp_path / "out"))
        assert code == 2 and len(stderr) == 1 and message in stderr[0], stderr


# --- resources -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("key", "value", "names", "budget"),
    [
        ("laps", "10000", "path.laps", []),
        ("feed_m_s", "0.000001", "planner.feed_m_s", []),
        ("servo_rate_hz", "100000.0", "planner.servo_rate_hz", ["--max-memory", "2G"]),
    ],
)
def test_a_job_too_big_for_the_budget_is_refused_with_the_figure(
    tmp_path: Path, key: str, value: str, names: str, budget: list[str]
) -> None:
    text = _replace(PLATE, key, value)
    job = str(_job(tmp_path, text))
    code, stderr = tools.run_cli("run", job, "--out", str(tmp_path / "o"), *budget)
    if code == 2 and "would need" not in stderr[0]:
        pytest.skip(f"the schema refuses {key} = {value} itself: {stderr[0]}")
    assert code == 2 and len(stderr) == 1, stderr
    assert re.search(r"at least [0-9.]+ [GT]iB of memory", stderr[0]), stderr
    assert names in stderr[0] and "--max-memory" in stderr[0]
    assert not (tmp_path / "o").exists()


def test_a_huge_workpiece_is_refused_for_its_removal_grid(tmp_path: Path) -> None:
    text = _replace(MIRROR, "aperture_m", "500.0")
    text = _replace(text, "radius_of_curvature_m", "1000.0")
    code, stderr = tools.run_cli("run", str(_job(tmp_path, text)), "--out", str(tmp_path / "o"))
    assert code == 2 and len(stderr) == 1, stderr
    assert "removal grid cells" in stderr[0] and "preston.grid_step_m" in stderr[0]


def test_the_budget_is_the_users_to_set() -> None:
    from process.job import load_job

    estimate = estimate_job(load_job())
    # The default job: 91.4 k samples delivered; the estimate is a lower bound.
    assert 85_000 <= estimate.samples <= 91_400
    # A lower bound within 20 % of the run's measured peak (385 MiB resident, the force
    # kernels loaded from numba's cache).
    assert 0.8 * 385 * 2**20 <= estimate.memory_bytes <= 385 * 2**20
    assert parse_memory("8G") == 8 * 2**30 and parse_memory("512MiB") == 512 * 2**20
    with pytest.raises(ValueError, match="at least 1M"):
        parse_memory("10")
    with pytest.raises(ValueError, match="must be a size"):
        parse_memory("lots")


def test_a_day_long_scenario_is_refused(tmp_path: Path) -> None:
    text = _replace(tools.FORCE_SCENARIO.read_text(), "duration_s", "86400.0")
    path = _job(tmp_path, text, "day.toml")
    out = str(tmp_path / "o")
    code, stderr = tools.run_cli("force", str(path), "--out", out, "--max-memory", "1G")
    # Refused before any work, by the scenario's own sample limit or by the memory budget: one
    # line naming the key, the value and the sample count, nothing written.
    assert code == 2 and len(stderr) == 1, stderr
    assert re.search(r"duration_s = 86400(\.0)?( s)?\b", stderr[0]), stderr[0]
    assert re.search(r"(8\.64e\+07|86,400,001) samples", stderr[0]), stderr[0]
    assert not Path(out).exists()


# --- injection and strict JSON in a real run --------------------------------------------------

HOSTILE = "$^$ </title><script>alert(1)</script> =cmd|' /C calc'!A0"


@pytest.fixture(scope="module")
def hostile_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The concave mirror (its approach has no contact: statistics that do not exist) under a
    name that is mathtext, HTML and a spreadsheet formula at once."""
    tmp = tmp_path_factory.mktemp("hostile")
    text = MIRROR.replace('name = "concave_mirror"', f"name = {json.dumps(HOSTILE)}")
    out = tmp / "out"
    code, stderr = tools.run_cli("run", str(_job(tmp, text)), "--out", str(out))
    assert code == 0, stderr
    return out


def test_a_hostile_name_is_text_in_the_page(hostile_run: Path) -> None:
    page = (hostile_run / "preview.html").read_text()
    head = page[: page.index("</head>")]
    assert "<script>alert(1)</script>" not in page
    assert "&lt;/title&gt;&lt;script&gt;alert(1)&lt;/script&gt;" in head
    assert head.count("<title>") == 1 and head.count("</title>") == 1


def test_a_hostile_name_draws_as_written(hostile_run: Path) -> None:
    for name in ("force.png", "trajectory.png", "removal.png"):
        assert (hostile_run / name).stat().st_size > 10_000


def test_report_json_is_rfc_8259_with_reasons_for_nulls(hostile_run: Path) -> None:
    def refuse(constant: str) -> None:
        raise ValueError(f"not RFC 8259 JSON: {constant}")

    report = json.loads((hostile_run / "report.json").read_text(), parse_constant=refuse)
    approach = report["force"]["per_segment"]["approach"]
    assert approach["samples"] == 0 and approach["mean_N"] is None
    assert "not in contact" in approach["null_reasons"]["mean_N"]
    assert report["job"] == HOSTILE


def test_text_cells_in_csv_are_quoted_and_never_formulas(tmp_path: Path) -> None:
    import csv

    import numpy as np

    from process.tables import csv_field, write_csv_columns

    values = np.array(["plain", 'a,"b"', "=1+1", "line\nbreak", "@SUM(A1)"])
    write_csv_columns(tmp_path / "t.csv", ("name", "x"), [values, np.arange(5.0)], ("s", "%.1f"))
    with (tmp_path / "t.csv").open(newline="") as stream:
        rows = list(csv.reader(stream))
    assert [r[0] for r in rows[1:]] == ["plain", 'a,"b"', "'=1+1", "line\nbreak", "'@SUM(A1)"]
    assert csv_field("-2") == "'-2"


def test_a_signal_inside_a_critical_section_waits_for_its_end(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The swap, the lock and the staging folder's removal are never cut short: the signal
    is raised when the section ends (a signal mask would not do: other threads take it)."""
    steps: list[str] = []

    @guarded
    def main_with_a_section(_argv: object) -> int:
        with interrupts.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            assert tools.wait_until(lambda: interrupts.received() is not None, 10.0)
            steps.append("the section went on")
        steps.append("after the section")  # never reached
        return 0

    assert main_with_a_section(["run"]) == 143
    assert steps == ["the section went on"]
    assert "interrupted by SIGTERM" in capsys.readouterr().err
    interrupts.check()  # after the CLI call nothing stays recorded: a later run starts clean


def _code_in(folder: str) -> dict[str, object]:
    """A busy function whose code says it lives in `folder` (as numba's or llvmlite's does)."""
    source = (
        "def busy(seconds, clock, steps, send):\n"
        "    send()\n"
        "    end = clock() + seconds\n"
        "    while clock() < end:\n"
        "        pass\n"
        "    steps.append('the fragile code went on')\n"
    )
    namespace: dict[str, object] = {}
    exec(compile(source, f"/site-packages/{folder}/fake.py", "exec"), namespace)
    return namespace


@pytest.mark.parametrize(("folder", "inside"), [("llvmlite", True), ("numba", True), ("x", False)])
def test_a_signal_inside_numba_or_llvmlite_is_raised_once_out_of_it(
    capsys: pytest.CaptureFixture[str], folder: str, inside: bool
) -> None:
    """Interrupting llvmlite's bookkeeping (a kernel loaded from the cache, an object's
    finaliser) crashed runs with SIGSEGV or a double free: the signal waits until the main
    thread is out of numba's and llvmlite's code, then is raised within RETRY_S."""
    steps: list[str] = []
    busy = _code_in(folder)["busy"]

    @guarded
    def main_with_fragile_code(_argv: object) -> int:
        send = lambda: os.kill(os.getpid(), signal.SIGINT)  # noqa: E731 - handled inside busy()
        busy(0.2, time.monotonic, steps, send)  # type: ignore[operator]
        start = time.monotonic()
        while time.monotonic() < start + 5.0:
            pass
        steps.append("never reached")
        return 0

    assert main_with_fragile_code(["run"]) == 130
    assert steps == (["the fragile code went on"] if inside else [])
    assert "interrupted by SIGINT" in capsys.readouterr().err


def test_a_deferred_signal_is_raised_once_and_a_second_one_at_once() -> None:
    busy = _code_in("numba")["busy"]
    steps: list[str] = []
    send = lambda: os.kill(os.getpid(), signal.SIGINT)  # noqa: E731
    with interrupts.handling():
        with pytest.raises(interrupts.Interrupted):
            busy(0.0, time.monotonic, steps, send)  # type: ignore[operator]  # retry armed
            interrupts.check()  # the next stage raises it first ...
        time.sleep(0.05)  # ... and the armed retry must not raise it again here
    assert steps == ["the fragile code went on"]
    # The user who insists: a second signal inside the fragile code is raised there.
    steps.clear()
    twice = lambda: [os.kill(os.getpid(), signal.SIGINT) for _ in range(2)]  # noqa: E731
    with interrupts.handling(), pytest.raises(interrupts.Interrupted):
        busy(0.2, time.monotonic, steps, twice)  # type: ignore[operator]
    assert steps == []


@pytest.mark.parametrize(
    "path",
    [
        'kind = "raster"\npitch_m = 0.01\nclear_aperture_radius_m = 0.03',
        'kind = "spiral"\npitch_m = 0.01\nouter_radius_m = 0.04',
    ],
)
def test_the_estimate_counts_the_path_of_every_kind(tmp_path: Path, path: str) -> None:
    from process.job import load_job

    head, _, rest = PLATE.partition("[path]")
    text = head + "[path]\n" + path + "\n\n[planner]" + rest.partition("[planner]")[2]
    job = load_job(_job(tmp_path, text))
    length = job.path.build_planar(job.workpiece).length
    assert length > 0.2  # a real path (raster 0.487 m, spiral 0.496 m)
    estimate = estimate_job(job)
    assert estimate.samples >= length / job.planner.feed_m_s * job.planner.servo_rate_hz
    assert f"path {length:.4g} m" in estimate.drivers
