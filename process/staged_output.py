"""Write a run's files all at once: into a hidden staging folder, then rename into place.

A run that fails (an exception inside the `with`) leaves the output folder as it was: no
half-written file that looks complete, and no file of an earlier run replaced.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from process.exceptions import OutputError

__all__ = ["StagedOutput"]


class StagedOutput:
    """Context manager: `path(name)` gives where to write `name`; all land on success.

    Args:
        directory: The output folder (created if missing).
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self._staging: Path | None = None
        self._names: list[str] = []

    def __enter__(self) -> StagedOutput:
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            self._staging = Path(tempfile.mkdtemp(prefix=".polishplan-", dir=self.directory))
        except OSError as exc:
            raise OutputError(f"cannot write into {self.directory}: {exc}") from exc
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
        """Stage a JSON file (numpy scalars and arrays converted)."""
        self.write_text(name, json.dumps(data, indent=2, default=_to_json) + "\n")

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        staging, self._staging = self._staging, None
        if staging is None:
            return
        try:
            if exc_type is None:
                missing = [n for n in self._names if not (staging / n).exists()]
                if missing:
                    raise OutputError(f"staged files were never written: {missing}")
                for name in self._names:
                    os.replace(staging / name, self.directory / name)
        finally:
            shutil.rmtree(staging, ignore_errors=True)


def _to_json(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
