"""SIGINT and SIGTERM as an exception the run cannot lose.

Python's default SIGINT handler raises `KeyboardInterrupt` wherever the main thread happens to
be, and code that catches `BaseException` swallows it: trimesh does, around its optional
imports, so 5 of 16 Ctrl-Cs in the first second of a run were lost and the run landed anyway.
Here the first signal is *recorded* and then raised as `Interrupted`; code that may have
swallowed it is caught up with by `check()` (each stage of a run, and the landing, call it),
and the CLI exits 128 + the signal number whenever a signal was recorded. Later signals only
record: the cleanup the first one started is not itself interrupted; inside `deferred()`
(the swap, the lock, the staging folder's removal) even the first one only records and is
raised at the end.

A signal that lands in numba's compiler or in llvmlite (a kernel's first call loads its machine
code from the cache, ~0.2 s; llvmlite's finalisers run whenever the collector frees its objects)
is not raised there: an exception in the middle of llvmlite's bookkeeping leaves a native object
disposed twice or half linked (a run stopped 10 ms into its export crashed with SIGSEGV or
"free(): double free", 2 in ~100 tries). It is recorded and raised `RETRY_S` later, once the
main thread is out of that code (SIGALRM re-delivers it; the block takes SIGALRM and the real
interval timer for itself), or at once after `FRAGILE_MAX_S` or at a second signal (a cold
cache compiles for seconds: the user who insists is not ignored). A signal is raised once:
`check()` and `deferred()` cancel a pending retry.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any

__all__ = ["LANDED", "Interrupted", "check", "deferred", "handling", "received", "reset_in_child"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """The run got SIGINT or SIGTERM (a BaseException: `except Exception` lets it through)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"interrupted by {self.name}")

    @property
    def name(self) -> str:
        """SIGINT or SIGTERM."""
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """128 + the signal number (130 for SIGINT, 143 for SIGTERM), as a shell reports it."""
        return 128 + self.signum


_received: list[int] = []
LANDED: list[Path] = []
"""Folders a run landed in since `handling()` began (the CLI's line after a late signal)."""


_state = {"deferring": 0, "raised": False, "fragile_since": -1.0}
RETRY_S = 0.01
"""How soon a signal that came inside numba or llvmlite is tried again [s]."""
FRAGILE_MAX_S = 5.0
"""A signal waits at most this long for numba or llvmlite to finish [s] (a kernel compiled on
a cold cache takes seconds): then, or at a second signal, it is raised where the code is."""
_FRAGILE = (f"{os.sep}numba{os.sep}", f"{os.sep}llvmlite{os.sep}")


def _reset_state() -> None:
    _state.update(deferring=0, raised=False, fragile_since=-1.0)


def _in_fragile_code(frame: FrameType | None) -> bool:
    """Whether the main thread is inside numba's or llvmlite's Python code."""
    while frame is not None:
        if any(part in frame.f_code.co_filename for part in _FRAGILE):
            return True
        frame = frame.f_back
    return False


def _cancel_retry() -> None:
    if threading.current_thread() is threading.main_thread():
        signal.setitimer(signal.ITIMER_REAL, 0.0)


def _raise_once() -> None:
    """Raise the first recorded signal; it is not raised again (a pending retry is cancelled)."""
    _cancel_retry()
    _state["raised"] = True
    raise Interrupted(_received[0])


def _raise_if_due(frame: FrameType | None) -> None:
    if _state["raised"] or _state["deferring"] or not _received:
        return
    if _in_fragile_code(frame) and len(_received) == 1:
        now = time.monotonic()
        if _state["fragile_since"] < 0.0:
            _state["fragile_since"] = now
        if now - _state["fragile_since"] < FRAGILE_MAX_S:
            signal.setitimer(signal.ITIMER_REAL, RETRY_S)  # again once out of it
            return
    _raise_once()


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    _raise_if_due(frame)


def _retry(_signum: int, frame: FrameType | None) -> None:
    _raise_if_due(frame)


def received() -> int | None:
    """The first signal recorded since `handling()` began, if any."""
    return _received[0] if _received else None


def check() -> None:
    """Raise `Interrupted` if a signal was recorded (even one whose exception was swallowed)."""
    if _received:
        _raise_once()


@contextlib.contextmanager
def handling(*, exiting: bool = False) -> Iterator[None]:
    """Install the handlers for the block (main thread only; elsewhere a no-op).

    Args:
        exiting: The process ends after the block (the console script): SIGINT and SIGTERM
            are then ignored instead of restored, so one that comes while Python shuts down
            does not kill a run that has finished (exit code and line already given).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    previous_alarm = signal.signal(signal.SIGALRM, _retry)
    # A file-size limit (ulimit -f) kills the process with SIGXFSZ by default; ignored, the
    # write fails with EFBIG instead and the run reports it in one line.
    previous_xfsz = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    # A signal that lands in a finaliser (__del__, a weakref callback) cannot propagate; Python
    # would print "Exception ignored in ..." for it. It is recorded: say nothing there.
    previous_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        if not isinstance(info.exc_value, Interrupted):
            previous_hook(info)

    sys.unraisablehook = unraisable
    _received.clear()
    LANDED.clear()
    _reset_state()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)  # first: no retry fires in here
        signal.signal(signal.SIGALRM, previous_alarm)
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_IGN if exiting else handler)
        signal.signal(signal.SIGXFSZ, previous_xfsz)
        sys.unraisablehook = previous_hook
        # Outside the block nothing is recorded: a later run in this process starts clean.
        _received.clear()
        _reset_state()


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A short critical section that a signal does not cut short.

    A signal that comes meanwhile is recorded and raised at its end. (A flag, not a signal
    mask: in a process with other threads the kernel gives a masked signal to another thread,
    and Python still runs the handler in the main thread.)
    """
    _state["deferring"] += 1
    try:
        yield
    finally:
        _state["deferring"] -= 1
    if _received and not _state["raised"] and not _state["deferring"]:
        _raise_once()


def reset_in_child() -> None:
    """In a forked child: default handlers, and SIGTERM when the parent dies.

    terminate() ends the child at once, and no orphan outlives a killed run.
    """
    with contextlib.suppress(ValueError):  # forked from a thread that is not the main one
        for s in (*SIGNALS, signal.SIGALRM):
            signal.signal(s, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
