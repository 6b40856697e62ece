"""SIGINT and SIGTERM at every stage of a run, and two runs into one folder (issue 15).

Each test waits for the stage it wants (the run's own progress lines), then signals: the run
exits 128 + the signal with one line, the folder holds the earlier run exactly or (a signal
that came after the swap) the new run whole, nothing is left beside it, and no child of the
run (the plotting child) outlives it.
"""

from __future__ import annotations

import importlib.util
import json
import signal
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "reliability_tools", Path(__file__).with_name("reliability_tools.py")
)
tools = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tools)

RUN_FILES = {
    "force.csv",
    "force.png",
    "preview.html",
    "program.pmc",
    "removal.csv",
    "removal.png",
    "report.json",
    "tif.csv",
    "trajectory.csv",
    "trajectory.png",
}


def _old_or_whole_new(folder: Path, old: dict[str, str]) -> str:
    files = {k: v for k, v in tools.folder_contents(folder).items()}
    if {k: v.decode(errors="replace") for k, v in files.items()} == old:
        return "old"
    assert set(files) == RUN_FILES, sorted(files)  # never a mix
    json.loads(files["report.json"])
    return "new"


@pytest.mark.parametrize(
    ("stage", "name"),
    [
        (r"\[1/6\] planning", "SIGTERM"),
        (r"\[4/6\] exporting", "SIGINT"),  # the plotting child is drawing
        (r"\[6/6\] writing outputs", "SIGTERM"),
        (r"^  preview: ", "SIGTERM"),  # its last line: landed, Python shutting down
    ],
)
def test_a_signal_stops_the_run_cleanly(tmp_path: Path, stage: str, name: str) -> None:
    folder = tmp_path / "out"
    old = tools.make_old_run(folder)
    run = tools.Cli("run", "--out", str(folder))
    try:
        run.wait_for(stage)
        kids = tools.children(run.pid)
        if "exporting" in stage:
            assert kids, "the plotting child should be drawing now"
        run.signal(tools.SIGNALS[name])
        code = run.finish()
    finally:
        run.kill()
    signum = tools.SIGNALS[name]
    if "preview" in stage and code == 0:  # the run had ended: the signal is ignored
        assert run.stderr == [] and _old_or_whole_new(folder, old) == "new"
        assert tools.debris(tmp_path) == []
        return
    assert code == 128 + signum, (run.stdout[-3:], run.stderr)
    assert len(run.stderr) == 1 and name in run.stderr[0], run.stderr
    assert "Traceback" not in "\n".join(run.stdout + run.stderr)
    landed = _old_or_whole_new(folder, old)
    if landed == "old":
        assert "nothing written" in run.stderr[0]
    else:
        assert "had landed" in run.stderr[0]
    assert tools.debris(tmp_path) == []
    assert all(tools.wait_until(lambda pid=pid: not tools.alive(pid)) for pid in kids), kids


def test_a_second_run_into_a_busy_folder_is_refused_and_the_first_lands(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    first = tools.Cli("run", "--out", str(folder))
    try:
        first.wait_for(r"\[1/6\] planning")
        code, stderr = tools.run_cli("run", "--out", str(folder))
        assert code == 2, stderr
        assert len(stderr) == 1 and f"PID {first.pid}" in stderr[0], stderr
        assert first.finish() == 0, first.stderr
    finally:
        first.kill()
    assert {p.name for p in folder.iterdir()} == RUN_FILES
    assert tools.debris(tmp_path) == []


def test_sigint_while_the_live_viewer_serves_stops_it(tmp_path: Path) -> None:
    """After the run landed: the viewer's server is ended, the run stays."""
    folder = tmp_path / "out"
    run = tools.Cli("run", "--out", str(folder), "--preview")
    try:
        run.wait_for(r"live preview: http://127\.0\.0\.1:")
        servers = tools.children(run.pid)
        assert servers
        run.signal(signal.SIGINT)
        assert run.finish() == 130
    finally:
        run.kill()
    assert "stopped by SIGINT" in run.stderr[-1] and "had landed" in run.stderr[-1]
    assert {p.name for p in folder.iterdir()} == RUN_FILES
    assert all(tools.wait_until(lambda pid=pid: not tools.alive(pid)) for pid in servers)


@pytest.mark.parametrize(
    "library",
    [
        "_multiarray_umath",  # numpy: the first import of the run
        "libllvmlite",  # numba
        "_ckdtree",  # scipy.spatial, which trimesh imports inside `except BaseException`
        "libspatialindex",  # rtree, the same
    ],
)
def test_an_early_sigint_is_never_lost(tmp_path: Path, library: str) -> None:
    """The moment is when the run has mapped `library` (read from /proc/PID/maps): during
    the imports, where trimesh used to swallow 5 of 16 Ctrl-Cs and the run landed anyway."""
    folder = tmp_path / "out"
    old = tools.make_old_run(folder)
    run = tools.Cli("run", "--out", str(folder))
    try:
        maps = Path(f"/proc/{run.pid}/maps")
        assert tools.wait_until(lambda: run.process.poll() is None and library in maps.read_text())
        run.signal(signal.SIGINT)
        code = run.finish()
    finally:
        run.kill()
    assert code == 130, (run.stdout[-3:], run.stderr)
    assert run.stderr == [
        "polishplan run: interrupted by SIGINT; nothing written, an earlier run is left as it was"
    ]
    assert _old_or_whole_new(folder, old) == "old"
    assert tools.debris(tmp_path) == []


@pytest.mark.parametrize(
    ("args", "stage"),
    [
        ((), r"\[4/6\] exporting"),  # the plotting child
        (("--preview",), r"live preview: http://127\.0\.0\.1:"),  # the viewer's server
    ],
)
def test_no_child_outlives_a_killed_run(tmp_path: Path, args: tuple[str, ...], stage: str) -> None:
    """SIGKILL cannot be handled: the children end because they asked the kernel to
    (PR_SET_PDEATHSIG). Sharp for the viewer's server (it would serve for ever); the plotting
    child would also end by itself within about a second (its pipe breaks), so that case
    only shows it does not hang on."""
    run = tools.Cli("run", "--out", str(tmp_path / "out"), *args)
    try:
        run.wait_for(stage)
        kids = tools.children(run.pid)
        assert kids
        run.signal(signal.SIGKILL)
        assert run.finish() == -signal.SIGKILL
    finally:
        run.kill()
    assert all(tools.wait_until(lambda pid=pid: not tools.alive(pid), 30.0) for pid in kids)


def test_a_killed_run_leaves_its_plots_only_in_its_staging_folder(tmp_path: Path) -> None:
    """The plotting child draws into the staging folder, not /tmp: after a SIGKILL the only
    trace is the staging folder beside --out, which the next run into it removes."""
    scratch_tmp = tmp_path / "tmp"
    scratch_tmp.mkdir()
    run = tools.Cli("run", "--out", str(tmp_path / "out"), env={"TMPDIR": str(scratch_tmp)})
    try:
        run.wait_for(r"\[4/6\] exporting")  # the plotting child is drawing
        assert tools.children(run.pid)
        run.signal(signal.SIGKILL)
        assert run.finish() == -signal.SIGKILL
    finally:
        run.kill()
    assert list(scratch_tmp.iterdir()) == []
    staging = [p for p in tmp_path.iterdir() if "-stage-" in p.name]
    assert len(staging) == 1 and (staging[0] / ".scratch-plots").is_dir()


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_a_signal_while_the_command_starts_is_one_line(tmp_path: Path, name: str) -> None:
    """Between `process.cli`'s first import and `main`'s handlers: exit 128 + signal, one line.

    The subprocess runs a copy of the console script, which signals itself right after the
    import, before `main` runs: deterministic, unlike a timed signal.
    """
    import subprocess
    import sys

    script = tmp_path / "polishplan"
    script.write_text(
        "import os, signal, sys, time\n"
        "import process.cli\n"
        f"os.kill(os.getpid(), signal.{name})\n"
        "time.sleep(5)\n"
        "print('not stopped')\n"
    )
    run = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=60, check=False
    )
    assert run.returncode == 128 + getattr(signal, name), (run.returncode, run.stderr)
    assert run.stderr.strip().splitlines() == [
        f"polishplan: stopped by {name} while starting; nothing was written"
    ]
    assert "not stopped" not in run.stdout


def test_importing_the_cli_keeps_the_importers_handlers() -> None:
    import subprocess
    import sys

    code = (
        "import signal; before = signal.getsignal(signal.SIGINT); import process.cli; "
        "assert signal.getsignal(signal.SIGINT) is before, signal.getsignal(signal.SIGINT)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
