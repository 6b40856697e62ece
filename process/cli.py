"""The `polishplan` command line (design.md, "Contracts other tools read").

Exit codes: 0 ok, 1 the job ran but a check failed (limits, force bound), 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from process import (
    _early_signals,  # noqa: F401  (first: handlers while starting)
    interrupts,
)
from process.cli_guard import guarded

if TYPE_CHECKING:
    from process.report import ProgramReport

__all__ = ["EXIT_BAD_INPUT", "EXIT_CHECK_FAILED", "EXIT_OK", "main"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2
LOOPBACK = "127.0.0.1"
"""Servers listen here unless `--host` says otherwise (design.md)."""


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a TCP port in [1, 65535]")
    return port


def _add_reliability_options(parser: argparse.ArgumentParser, *, budget: bool) -> None:
    """--debug (a traceback log on an internal error) and --max-memory (the budget)."""
    parser.add_argument(
        "--debug",
        action="store_true",
        help="on an internal error, write the traceback to a log beside the output folder",
    )
    if budget:
        parser.add_argument(
            "--max-memory",
            metavar="SIZE",
            help="refuse jobs estimated to need more memory, e.g. 8G (default: half of "
            "this machine's memory)",
        )


def _add_host_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--host",
        default=LOOPBACK,
        help="address to serve on (default 127.0.0.1: this machine only; another address "
        "shares the viewer with the network)",
    )


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="polishplan",
        description="Offline programming for the 5-DOF hybrid optical polishing robot.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="plan, simulate and export a polishing job")
    run.add_argument("job", nargs="?", help="job file (TOML); default: the aluminium plate")
    run.add_argument("--out", default="out", help="output folder (default: ./out)")
    run.add_argument("--preview", action="store_true", help="open the live meshcat viewer")
    _add_host_option(run)
    _add_reliability_options(run, budget=True)
    force = sub.add_parser("force", help="run one force-control scenario (no robot)")
    force.add_argument("scenario", help="scenario file (TOML), e.g. examples/force/*.toml")
    force.add_argument("--out", default="out", help="output folder (default: ./out)")
    _add_reliability_options(force, budget=True)
    check = sub.add_parser("check-program", help="verify an exported motion program")
    check.add_argument("program", help="program file (.pmc)")
    check.add_argument("--robot", help="robot geometry file (default: the built-in robot)")
    check.add_argument(
        "--dialect",
        choices=("turbo", "power"),
        help="read the program as this dialect (default: the one its header states)",
    )
    check.add_argument(
        "--tolerance",
        type=float,
        metavar="METRES",
        help="largest tool-tip distance from the plan [m] (default: the header's tolerance)",
    )
    _add_reliability_options(check, budget=False)
    view = sub.add_parser("view", help="serve a finished run's preview")
    view.add_argument("directory", help="output folder of a run")
    view.add_argument("--port", type=_port, default=7100, help="first port to try (default 7100)")
    _add_host_option(view)
    _add_reliability_options(view, budget=False)
    _add_sweep_parser(sub)
    return parser


def _warn_if_shared(command: str, host: str) -> None:
    if host != LOOPBACK:
        print(
            f"polishplan {command}: warning: serving on {host}: other machines can reach it",
            file=sys.stderr,
        )


def _memory_budget(args: argparse.Namespace) -> int:
    from process.resources import default_memory_budget, parse_memory

    text = getattr(args, "max_memory", None)
    return default_memory_budget() if text is None else parse_memory(text)


def _shown(text: str) -> str:
    """A name from a file, for the terminal, its control characters escaped.

    An ESC in a job's name recoloured the terminal; a CR overwrote the line.
    """
    return "".join(
        c if c.isprintable() else f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}"
        for c in text
    )


def _figure(value: float | None, spec: str) -> str:
    """A report figure, or "n/a" where it does not exist (NaN; null in report.json)."""
    return "n/a" if value is None or not math.isfinite(value) else format(value, spec)


def _add_sweep_parser(sub: argparse._SubParsersAction) -> None:
    sweep = sub.add_parser("sweep", help="run a job over a grid or random draws of its parameters")
    sweep.add_argument("sweep", help="sweep file (TOML), e.g. examples/sweep_stiffness.toml")
    sweep.add_argument("--out", help="output folder (default: ./out/<sweep file's name>)")
    sweep.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:8786)")
    sweep.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    _add_reliability_options(sweep, budget=False)


def _command_sweep(args: argparse.Namespace) -> int:
    from process.sweep_command import run_sweep_command

    return run_sweep_command(args)


def _print_table(rows: Sequence[tuple[str, str]]) -> None:
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def _command_force(args: argparse.Namespace) -> int:
    from force_control import load_scenario
    from process.force_run import run_force_scenario
    from process.output_folder import OutputLock, check_output_folder
    from process.resources import (
        check_budget,
        check_input_file,
        check_output_room,
        estimate_scenario,
    )

    budget = _memory_budget(args)
    check_input_file(args.scenario, "scenario file")
    folder = check_output_folder(args.out)
    with OutputLock(folder):
        estimate = estimate_scenario(load_scenario(args.scenario))
        check_budget(estimate, budget)
        check_output_room(estimate, folder)
        print(f"polishplan force: simulating {args.scenario}", flush=True)
        result = run_force_scenario(args.scenario, args.out)
    report = result.report
    stats = report.force_error_in_contact
    rows = [
        ("scenario", _shown(report.scenario)),
        ("duration", f"{report.duration_s:.3f} s at {report.rate_hz:.0f} Hz"),
        (
            "force error mean / rms / max",
            f"{_figure(stats.mean_N, '+.3f')} / {_figure(stats.rms_N, '.3f')} / "
            f"{_figure(stats.max_abs_N, '.3f')} N",
        ),
        ("time outside ±1 N", f"{stats.time_outside_band_s:.3f} s"),
        (
            "peak force / margin",
            f"{_figure(stats.peak_force_N, '.2f')} N / {_figure(stats.safety_margin_N, '.2f')} N",
        ),
        (
            "time above the limit / k_e estimate error",
            f"{report.safety.time_above_limit_s:.3f} s / "
            f"{_figure(report.safety.k_e_hat_final_error_percent, '+.0f')} %",
        ),
    ]
    for step in report.steps:
        m = step.metrics
        rows.append(
            (
                f"step {step.from_N:g} -> {step.to_N:g} N at {step.t_s:g} s",
                f"rise {_figure(m.rise_time_s, '.3f')} s, overshoot "
                f"{m.overshoot_percent:.1f} %, settling {_figure(m.settling_time_s, '.3f')} s",
            )
        )
    rows.append(("outputs", str(Path(args.out) / "{force.csv, force.png, report.json}")))
    _print_table(rows)
    for warning in report.warnings:
        print(f"  warning: {warning}")
    if not result.passed:
        print("polishplan force: the contact force exceeded the safety limit", file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def _command_run(args: argparse.Namespace) -> int:
    from process.output_folder import OutputLock, check_output_folder
    from process.resources import use_memory_budget

    budget = _memory_budget(args)
    if args.job is not None:
        from process.resources import check_input_file

        check_input_file(args.job, "job file")
    folder = check_output_folder(args.out)
    with OutputLock(folder), use_memory_budget(budget):
        # A second run into the same folder: exit 2 naming this one. The job's mesh files and
        # measured map are checked against the budget as they are loaded.
        return _run_locked(args, folder, budget)


def _run_files(folder: Path) -> list[str]:
    """The files the run wrote (its tables are CSV or Parquet: `[output] csv_max_rows`)."""
    from process.staged_output import RUN_FILES

    return sorted(p.name for p in folder.iterdir() if p.name in RUN_FILES)


def _program_line(program: ProgramReport | None) -> str:
    """The run summary's line about the motion program (none in a figures-only run)."""
    if program is None:
        return "n/a (not exported)"
    where = (
        "rotary stream"
        if program.mode == "rotary"
        else "PROG " + ", ".join(map(str, program.programs))
    )
    return (
        f"{program.dialect}, {where}: {program.lines} lines, {program.pvt_segments} PVT "
        f"segments, tip within {program.max_tip_deviation_m * 1e3:.4f} mm of the plan"
    )


def _run_locked(args: argparse.Namespace, folder: Path, budget: int) -> int:
    from process.job import load_job
    from process.job_run import RUN_STAGES, run_job
    from process.resources import (
        check_budget,
        check_output_room,
        check_program_lines,
        estimate_job,
    )

    job = load_job(args.job)
    estimate = estimate_job(job)
    check_budget(estimate, budget)
    check_program_lines(job)
    check_output_room(estimate, folder)
    print(f"polishplan run: {_shown(job.name)} ({_shown(job.source)})", flush=True)
    stage = {"n": 0}
    clock = {"t": time.perf_counter()}

    tty = sys.stdout.isatty()
    stages = len(RUN_STAGES)
    started = {"t": time.perf_counter()}

    def progress(message: str) -> None:
        # On a terminal one bar over the stages, redrawn in place with the elapsed time; in a
        # log, one plain line per stage.
        interrupts.check()  # an interrupt that something swallowed ends the run here
        stage["n"] += 1
        elapsed = time.perf_counter() - started["t"]
        if tty:
            done = stage["n"] - 1
            bar = "#" * (4 * done) + "." * (4 * (stages - done))
            print(
                f"\r  [{bar}] {stage['n']}/{stages} {message:<60.60s} {elapsed:6.1f} s",
                end="",
                flush=True,
            )
        else:
            print(f"  [{stage['n']}/{stages}] {message} ... ({elapsed:.1f} s)", flush=True)

    from planner import LimitViolationError

    try:
        result = run_job(job, args.out, progress)
    except LimitViolationError as exc:
        print(f"polishplan run: check failed, nothing written: {exc}", file=sys.stderr)
        return EXIT_CHECK_FAILED
    if tty:
        bar = "#" * (4 * stages)
        print(
            f"\r  [{bar}] {stages}/{stages} done{'':<56s} "
            f"{time.perf_counter() - started['t']:6.1f} s",
            flush=True,
        )
    report = result.report
    planner = report.planner
    feed = planner.feed
    polish = report.force.per_segment["polish"].statistics
    usage = planner.verification
    durations = planner.segment_durations_s
    program, scene = report.program, result.scene
    if program is None or scene is None:  # run_job with an output folder makes both
        raise RuntimeError("run_job made no program or preview")
    rows = [
        ("job", f"{_shown(report.job)} on the {_shown(report.workpiece)}"),
        ("path length", f"{report.path_length_m:.4f} m"),
        (
            "duration",
            f"{report.duration_s:.2f} s (approach {durations['approach']:.2f} s, polish "
            f"{durations['polish']:.2f} s, retract {durations['retract']:.2f} s)",
        ),
        (
            "feed",
            f"{1e3 * feed.mean_m_s:.3f} mm/s mean, "
            f"{100 * feed.fraction_within_1_percent:.1f} % of the path within ±1 %",
        ),
        ("slowed stretches", str(len(feed.slow_regions))),
        (
            "largest speed / acceleration use",
            f"{max(usage.velocity_usage.values()):.0%} / "
            f"{max(usage.acceleration_usage.values()):.0%}",
        ),
        ("largest position range use", f"{max(usage.position_usage.values()):.0%}"),
        (
            "force error (polish) mean / rms / max",
            f"{polish.mean_N:+.3f} / {polish.rms_N:.3f} / {polish.max_abs_N:.3f} N",
        ),
        ("time outside ±1 N (polish)", f"{polish.time_outside_band_s:.3f} s"),
        (
            "peak force / safety margin",
            f"{report.force.peak_N:.2f} N / {report.force.safety_margin_N:.2f} N",
        ),
        (
            "removal (Preston)",
            f"peak {report.removal.peak_depth_m * 1e9:.1f} nm, mean along the path "
            f"{report.removal.mean_depth_along_path_m * 1e9:.1f} nm; force error changes it by "
            f"{100 * report.removal.force_error_effect.relative_rms_along_path:.2f} % rms",
        ),
        ("runtime", f"{time.perf_counter() - clock['t']:.2f} s"),
        ("motion program", _program_line(report.program)),
    ]
    figuring = report.figuring
    if figuring is not None:
        rows.append(
            (
                "figuring",
                f"{figuring.initial_rms_m * 1e9:.2f} -> {figuring.residual_rms_m * 1e9:.2f} nm RMS "
                f"(the dwell map alone: {figuring.ideal_residual_rms_m * 1e9:.2f} nm), "
                f"{figuring.process_time_s / 3600:.2f} h of dwell",
            )
        )
    rows.append(("outputs", f"{args.out}/{{{', '.join(_run_files(Path(args.out)))}}}"))
    _print_table(rows)
    print(f"  preview: {Path(args.out).resolve() / 'preview.html'} (standalone, opens offline)")
    code = EXIT_OK
    if not result.passed:
        print("polishplan run: a check failed (see report.json, checks)", file=sys.stderr)
        code = EXIT_CHECK_FAILED
    if args.preview:
        from process.visualization import serve_preview

        _warn_if_shared("run", args.host)
        with serve_preview(scene, host=args.host) as live:
            print(f"  live preview: {live.url} (Ctrl-C to stop)", flush=True)
            while True:  # until SIGINT/SIGTERM (interrupts): the server is stopped on the way
                time.sleep(3600.0)
    return code


def _command_view(args: argparse.Namespace) -> int:
    import errno
    import functools
    import http.server
    import socket

    folder = Path(args.directory)
    page = folder / "preview.html"
    if not page.is_file():
        print(
            f"polishplan view: error: {folder} holds no finished run (no preview.html); "
            "run `polishplan run --out DIR` first",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    server = None
    last = min(args.port + 49, 65535)
    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    server_class = type("Server", (http.server.ThreadingHTTPServer,), {"address_family": family})
    for port in range(args.port, last + 1):  # a busy port moves to the next free one
        try:
            server = server_class((args.host, port), handler)
            break
        except OSError as exc:
            if exc.errno in (errno.EADDRNOTAVAIL, errno.EAFNOSUPPORT) or isinstance(
                exc, socket.gaierror
            ):
                raise ValueError(f"--host {args.host}: cannot serve on it: {exc}") from None
            continue
    if server is None:
        print(f"polishplan view: error: no free port in {args.port}-{last}", file=sys.stderr)
        return EXIT_BAD_INPUT
    _warn_if_shared("view", args.host)
    host = f"[{args.host}]" if family == socket.AF_INET6 else args.host
    url = f"http://{host}:{server.server_address[1]}/preview.html"
    print(f"polishplan view: {url} (Ctrl-C to stop)", flush=True)
    try:
        server.serve_forever()
    finally:  # SIGINT/SIGTERM (interrupts) end it
        server.server_close()
    return EXIT_OK


def _command_check_program(args: argparse.Namespace) -> int:
    from process.program_check import check_program
    from process.resources import MAX_PROGRAM_FILE_BYTES, check_input_file
    from robot_description import HybridRobot, load_geometry

    tolerance = args.tolerance
    if tolerance is not None and not 0.0 < tolerance <= 1e-2:
        print(
            f"polishplan check-program: error: --tolerance {tolerance!r}: must be in (0, 0.01] m",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    check_input_file(args.program, "program file", MAX_PROGRAM_FILE_BYTES)
    if args.robot:
        check_input_file(args.robot, "geometry file")

    robot = HybridRobot(load_geometry(args.robot) if args.robot else None)
    result = check_program(args.program, robot, dialect=args.dialect, tolerance_m=tolerance)
    figures = result.figures
    rows = [("program", args.program)]
    if "pvt_segments" in figures:
        rows.append(("PVT segments", str(figures["pvt_segments"])))
    if "duration_s" in figures:
        rows.append(("duration", f"{figures['duration_s']:.3f} s"))
        rows.append(
            (
                "peak speed / acceleration use",
                f"{figures['peak_speed_usage']:.0%} / {figures['peak_acceleration_usage']:.0%}",
            )
        )
        if figures.get("limit_usage"):  # none where no pose has the program's leg lengths
            usage = max(figures["limit_usage"].values())
            rows.append(("largest position range use", f"{usage:.0%}"))
    if "max_tip_deviation_m" in figures:
        rows.append(
            ("tip deviation from the plan", f"{figures['max_tip_deviation_m'] * 1e3:.5f} mm")
        )
    _print_table(rows)
    for warning in result.warnings:
        print(f"  warning: {warning}")
    for error in result.errors:
        print(f"polishplan check-program: {error}", file=sys.stderr)
    if result.valid:
        print(
            f"  valid ({figures.get('dialect')}): syntax, header and sha256, limits, continuity"
            + (", path" if "max_tip_deviation_m" in figures else "")
        )
        return EXIT_OK
    return EXIT_BAD_INPUT if result.syntax_error else EXIT_CHECK_FAILED


@guarded  # no traceback ever reaches the user (process/cli_guard.py)
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `polishplan` console script; returns the exit code."""
    args = _build_parser().parse_args(argv)
    try:
        if args.command == "force":
            return _command_force(args)
        if args.command == "run":
            return _command_run(args)
        if args.command == "check-program":
            return _command_check_program(args)
        if args.command == "sweep":
            return _command_sweep(args)
        return _command_view(args)
    except ValueError as exc:  # every bad-input error of the packages subclasses ValueError
        # One line, whatever the message holds (numpy's CSV errors span lines).
        print(f"polishplan {args.command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
