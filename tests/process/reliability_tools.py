"""Helpers of the reliability tests: the CLI in a subprocess, its output lines as they come,
its children and its listening sockets read from /proc."""

from __future__ import annotations

import ipaddress
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).parents[2]
FORCE_SCENARIO = ROOT / "examples" / "force" / "step_10_30.toml"
TIMEOUT_S = 180.0
"""Generous: two cores shared by several test runs; every wait ends on a condition."""


class Cli:
    """`polishplan ARGS` in a subprocess; stdout and stderr read line by line as they come."""

    def __init__(
        self,
        *args: str,
        preexec_fn: Callable[[], None] | None = None,
        cwd: Path = ROOT,
        env: dict[str, str] | None = None,
    ) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-m", "process.cli", *args],
            cwd=cwd,
            env=None if env is None else {**os.environ, **env},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=preexec_fn,
        )
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._threads = [
            threading.Thread(target=self._read, args=(self.process.stdout, self.stdout, True)),
            threading.Thread(target=self._read, args=(self.process.stderr, self.stderr, False)),
        ]
        for thread in self._threads:
            thread.daemon = True
            thread.start()

    def _read(self, stream, sink: list[str], announce: bool) -> None:
        for line in stream:
            sink.append(line.rstrip("\n"))
            if announce:
                self._lines.put(line)
        if announce:
            self._lines.put(None)

    @property
    def pid(self) -> int:
        return self.process.pid

    def wait_for(self, pattern: str, timeout_s: float = TIMEOUT_S) -> str:
        """The first stdout line matching `pattern` (from now on); fails at EOF or timeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                line = self._lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no line matching {pattern!r} in {timeout_s} s") from None
            if line is None:
                raise AssertionError(
                    f"ended before {pattern!r}: stdout {self.stdout[-5:]} stderr {self.stderr}"
                )
            if re.search(pattern, line):
                return line

    def finish(self, timeout_s: float = TIMEOUT_S) -> int:
        code = self.process.wait(timeout=timeout_s)
        for thread in self._threads:
            thread.join(timeout=timeout_s)
        return code

    def signal(self, signum: int) -> None:
        self.process.send_signal(signum)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=TIMEOUT_S)


def run_cli(*args: str, preexec_fn: Callable[[], None] | None = None) -> tuple[int, list[str]]:
    """Run to the end: (exit code, stderr lines)."""
    cli = Cli(*args, preexec_fn=preexec_fn)
    return cli.finish(), cli.stderr


def children(pid: int) -> list[int]:
    """Direct children of `pid` (all its threads), from /proc."""
    out: list[int] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return out
    for task in tasks:
        try:
            text = Path(f"/proc/{pid}/task/{task}/children").read_text()
        except OSError:
            continue
        out.extend(int(x) for x in text.split())
    return out


def alive(pid: int) -> bool:
    """Running (a zombie, finished but not reaped, counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


def wait_until(condition: Callable[[], bool], timeout_s: float = TIMEOUT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def _socket_inodes(pid: int) -> set[int]:
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        match = re.fullmatch(r"socket:\[(\d+)\]", target)
        if match:
            inodes.add(int(match.group(1)))
    return inodes


def _address(hex_address: str, family: int) -> str:
    raw = bytes.fromhex(hex_address)
    if family == socket.AF_INET:
        return str(ipaddress.IPv4Address(raw[::-1]))
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
    return str(ipaddress.IPv6Address(words))


def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket `pid` listens on, read from /proc/net/tcp{,6}."""
    inodes = _socket_inodes(pid)
    out = []
    for name, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        try:
            lines = Path(f"/proc/{pid}/net/{name}").read_text().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], int(fields[9])
            if state == "0A" and inode in inodes:  # TCP_LISTEN
                address, port = local.split(":")
                out.append((_address(address, family), int(port, 16)))
    return out


def is_loopback(address: str) -> bool:
    return ipaddress.ip_address(address).is_loopback


def limit_file_size(n_bytes: int) -> Callable[[], None]:
    """A preexec_fn: `ulimit -f` in the child."""

    def apply() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))

    return apply


def debris(parent: Path) -> list[str]:
    """What a run may leave beside its folder and must not: staging folders, locks."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".polishplan-"))


def make_old_run(folder: Path) -> dict[str, str]:
    """A stand-in earlier run: every file holds 'old <name>'."""
    folder.mkdir(parents=True, exist_ok=True)
    files = {
        name: f"old {name}"
        for name in ("trajectory.csv", "force.csv", "report.json", "program.pmc", "force.png")
    }
    for name, text in files.items():
        (folder / name).write_text(text)
    return files


def folder_contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}
