"""Land a run's files all at once: a whole staged folder swapped in with one rename.

The files are written into a hidden staging folder beside the output folder
(`.polishplan-<hash>-stage-*`, same filesystem); at the end the staging folder and the output
folder trade places in one `renameat2(RENAME_EXCHANGE)` (Linux; elsewhere two renames with a
moment in between where the folder is missing), and the old run is deleted. A reader that
opens the folder sees the old run or the new one, never a mix. A run that fails or is
interrupted (`interrupts`) before that rename leaves the old run as it was and nothing else.

What else the old folder holds (not a file a run writes, `RUN_FILES`) is carried over into
the new one by hard links: a run replaces the earlier run, not the user's own files.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import shutil
import stat
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from process import interrupts
from process.exceptions import OutputError
from process.output_folder import OutputLock, check_output_folder, hidden_name

__all__ = ["RUN_FILES", "StagedOutput", "dumps_strict"]

RUN_FILES = frozenset(
    {
        "trajectory.csv",
        "trajectory.parquet",
        "force.csv",
        "force.parquet",
        "program.pmc",
        "removal.csv",
        "removal.png",
        "tif.csv",
        "dwell.csv",
        "residual.csv",
        "figuring.png",
        "force.png",
        "trajectory.png",
        "preview.html",
        "report.json",
    }
)
"""Files a run writes into its folder (design.md): a new run never carries these over from an
earlier one (a run without [figuring] must not keep an earlier run's dwell.csv)."""

_WRITE_ERRORS = {
    errno.ENOSPC,
    errno.EDQUOT,
    errno.EFBIG,
    errno.EROFS,
    errno.EACCES,
    errno.EPERM,
    errno.EIO,
    errno.ENAMETOOLONG,
}


class StagedOutput:
    """Context manager: `path(name)` gives where to write `name`; all land on success.

    Args:
        directory: The output folder (made if missing, with its parents).

    Raises:
        OutputLocationError: On enter, no run can write there (exit 2).
        OutputBusyError: On enter, another live run writes into the same folder.
        OutputError: A write failed (disk full, file-size limit): nothing landed.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self._staging: Path | None = None
        self._names: list[str] = []
        self._scratch: list[Path] = []
        self._lock: OutputLock | None = None

    def begin(self) -> StagedOutput:
        """Make the staging folder now, before the `with` block (which then lands it).

        A run that fails before its `with` block calls `abandon()`.
        """
        return self.__enter__()

    def scratch(self, name: str) -> Path:
        """A folder inside the staging folder for intermediate files; it never lands.

        The run's files made there must be moved to `path(...)` before the end (a rename on
        one filesystem); a run killed with SIGKILL leaves it only inside its staging folder,
        which the next run into the same folder removes.
        """
        if self._staging is None:
            raise OutputError("StagedOutput.scratch used before begin()")
        folder = self._staging / f".scratch-{name}"
        folder.mkdir()
        self._scratch.append(folder)
        return folder

    def abandon(self) -> None:
        """Remove the staging folder and release the lock: nothing lands (idempotent)."""
        self.__exit__(OutputError, None, None)

    def __enter__(self) -> StagedOutput:
        if self._staging is not None:  # begun early (begin)
            return self
        interrupts.check()
        folder = check_output_folder(self.directory)
        lock = OutputLock(folder)
        try:
            with interrupts.deferred():  # the staging folder is known as soon as it exists
                lock.__enter__()
                try:
                    self._staging = Path(
                        tempfile.mkdtemp(
                            prefix=hidden_name(folder, "stage") + "-", dir=folder.parent
                        )
                    )
                    # mkdtemp makes it 0700: the landed folder gets the old one's mode, else
                    # the usual.
                    self._staging.chmod(_folder_mode(folder))
                except OSError as exc:
                    lock.__exit__(None, None, None)
                    if self._staging is not None:
                        shutil.rmtree(self._staging, ignore_errors=True)
                        self._staging = None
                    raise OutputError(f"cannot write into {folder.parent}: {exc.strerror}") from exc
                self._folder, self._lock = folder, lock
        except interrupts.Interrupted as exc:
            # A signal that came while the staging folder was made is raised at the end of the
            # critical section, before `with` would call __exit__: clean up here.
            self.__exit__(type(exc), exc, exc.__traceback__)
            raise
        return self

    def path(self, name: str) -> Path:
        """Where to write the file `name` now; it lands in the folder at the end."""
        if self._staging is None:
            raise OutputError("StagedOutput used outside its with-block")
        self._names.append(name)
        return self._staging / name

    def write_text(self, name: str, text: str) -> None:
        """Stage a text file."""
        self.path(name).write_text(text, encoding="utf-8")

    def write_json(self, name: str, data: Any) -> None:
        """Stage a strict JSON file (RFC 8259: a NaN or infinity is an error, not written)."""
        self.write_text(name, dumps_strict(data) + "\n")

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        staging, self._staging = self._staging, None
        if staging is None:
            return
        lock, self._lock = self._lock, None
        try:
            if exc_type is None:
                missing = [n for n in self._names if not (staging / n).exists()]
                if missing:
                    raise OutputError(f"staged files were never written: {missing}")
                for folder in self._scratch:
                    shutil.rmtree(folder, ignore_errors=True)
                self._land(staging)
                if lock is not None:
                    lock.landed()
            elif isinstance(exc, OSError) and exc.errno in _WRITE_ERRORS:
                raise OutputError(
                    f"cannot write the outputs into {self.directory}: {exc.strerror}"
                    f"{f' ({exc.filename})' if exc.filename else ''}; nothing landed, an "
                    "earlier run there is left as it was"
                ) from exc
        finally:
            with interrupts.deferred():  # no half-deleted staging folder left behind
                shutil.rmtree(staging, ignore_errors=True)
                if lock is not None:
                    lock.__exit__(None, None, None)

    def _land(self, staging: Path) -> None:
        folder = self._folder
        interrupts.check()
        try:
            if folder.is_dir():
                _carry_over(folder, staging, set(self._names))
        except OSError as exc:
            raise OutputError(f"cannot carry {folder}'s other files over: {exc}") from exc
        with interrupts.deferred():  # the swap and the old run's deletion are not cut short
            interrupts.check()
            try:
                if not os.path.lexists(folder):
                    os.rename(staging, folder)
                    interrupts.LANDED.append(folder)
                    return
                if not _exchange(staging, folder):
                    old = staging.with_name(staging.name + "-old")
                    os.rename(folder, old)
                    try:
                        os.rename(staging, folder)
                    except OSError:
                        os.rename(old, folder)
                        raise
                    staging = old
            except OSError as exc:
                raise OutputError(f"cannot land the run in {folder}: {exc.strerror}") from exc
            interrupts.LANDED.append(folder)
            shutil.rmtree(staging, ignore_errors=True)  # now the old run


def _folder_mode(folder: Path) -> int:
    try:
        return stat.S_IMODE(folder.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o777 & ~umask


def _carry_over(folder: Path, staging: Path, written: set[str]) -> None:
    """Hard-link everything of `folder` that is not a run's file into `staging`."""
    for entry in os.scandir(folder):
        if entry.name in written or entry.name in RUN_FILES:
            continue
        target = staging / entry.name
        if entry.is_dir(follow_symlinks=False):
            shutil.copytree(entry.path, target, symlinks=True, copy_function=os.link)
        else:
            os.link(entry.path, target, follow_symlinks=False)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically; False where the system cannot (then nothing changed)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    result = renameat2(
        _AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), ctypes.c_uint(_RENAME_EXCHANGE)
    )
    if result == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def dumps_strict(data: Any) -> str:
    """JSON text of `data` (numpy scalars and arrays converted), RFC 8259 strict.

    Raises:
        OutputError: `data` holds a NaN or an infinity (a figure that should exist and does
            not is a bug; a figure that cannot exist is None with a reason beside it).
    """
    try:
        return json.dumps(data, indent=2, default=_to_json, allow_nan=False)
    except ValueError as exc:
        where = ", ".join(_non_finite_keys(data)) or "?"
        raise OutputError(f"a figure of the report is not finite ({where}): a bug") from exc


def _non_finite_keys(data: Any, prefix: str = "") -> list[str]:
    if isinstance(data, dict):
        return [k for key, v in data.items() for k in _non_finite_keys(v, f"{prefix}{key}.")]
    if isinstance(data, list | tuple):
        return [k for i, v in enumerate(data) for k in _non_finite_keys(v, f"{prefix}{i}.")]
    with contextlib.suppress(TypeError, ValueError):
        if isinstance(data, float | np.floating) and not np.isfinite(data):
            return [f"{prefix.rstrip('.')} = {data}"]
        if isinstance(data, np.ndarray) and not np.all(np.isfinite(data)):
            return [prefix.rstrip(".")]
    return []


def _to_json(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
