"""SIGINT/SIGTERM while the `polishplan` command starts: one line, exit 128 + signal.

Imported first, by `process`'s `__init__`. In the console script (and `python -m process.cli`) it
installs handlers that print one line and exit 130 / 143 without a traceback, until `main`
installs its own (`process.interrupts.handling`). Nothing has been read or written yet. A
module that merely imports `process.cli` (the tests) keeps its own handlers. What remains is
Python's own start-up before this package loads (site, an editable install's .pth: ~30-50 ms
here): there Python's default behaviour applies.
"""

from __future__ import annotations

import signal
import sys
from types import FrameType


def _stopped_while_starting(signum: int, _frame: FrameType | None) -> None:
    name = signal.Signals(signum).name
    print(f"polishplan: stopped by {name} while starting; nothing was written", file=sys.stderr)
    raise SystemExit(128 + signum)


def is_console_script() -> bool:
    """True in the `polishplan` command or `python -m process.cli`, not in an importer.

    Judged by the interpreter's own command line (`sys.orig_argv`), so a child process that
    re-imports the command's main module (multiprocessing's spawn: Dask's workers) is not it.
    """
    argv = getattr(sys, "orig_argv", sys.argv)
    script = argv[1].rsplit("/", 1)[-1] if len(argv) > 1 else ""
    return script == "polishplan" or argv[1:3] == ["-m", "process.cli"]


if is_console_script():
    for _signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_signum, _stopped_while_starting)
