"""Reading input files (TOML and the files they name), and dotted-key overrides.

Every input file goes through `read_toml` or `check_input_file`: a folder, a device, a missing
or unreadable file, or one too large is an error naming the key and the path, never a hang on
`/dev/zero` or a traceback.
"""

from __future__ import annotations

import copy
import math
import os
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from robot_description.schema.models import SchemaError

__all__ = ["MAX_FILE_BYTES", "apply_overrides", "check_input_file", "format_bytes", "read_toml"]

MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest TOML file read [bytes]."""


def format_bytes(n_bytes: float) -> str:
    """A size for messages: '4 MiB', '1.5 GiB' (1024-based)."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("kiB", 2**10)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} B"


def check_input_file(
    path: str | Path,
    key: str,
    error: type[ValueError] = SchemaError,
    *,
    max_bytes: int | None = None,
    missing_ok: bool = False,
) -> Path:
    """`path` if it names a readable regular file, else `error` naming `key` and the path.

    Nothing is opened: a device (`/dev/zero`), a FIFO or a folder is refused before a byte is
    read, and so is a file over `max_bytes`. `missing_ok`: a missing file passes (the loader
    says so in its own words).
    """
    path = Path(path)
    shown = repr(str(path)[:200])
    try:
        info = path.stat()
    except FileNotFoundError:
        if missing_ok:
            return path
        raise error(f"{key} = {shown}: no such file") from None
    except (OSError, ValueError) as exc:  # too long a name, a NUL byte, no permission
        raise error(f"{key} = {shown}: cannot be read ({exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{key} = {shown}: is a folder, must be a file")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{key} = {shown}: is not a regular file (a device or a pipe?)")
    if max_bytes is not None and info.st_size > max_bytes:
        raise error(
            f"{key} = {shown}: {format_bytes(info.st_size)}; may be at most "
            f"{format_bytes(max_bytes)}"
        )
    if not os.access(path, os.R_OK):
        raise error(f"{key} = {shown}: is not readable")
    return path


def read_toml(path: str | Path, what: str, error: type[ValueError] = SchemaError) -> dict[str, Any]:
    """The parsed TOML file.

    Args:
        path: The file.
        what: What it is, for messages ("job", "scenario", "geometry").
        error: The error class to raise.

    Raises:
        error: "<path>: ..." when the file is missing, not a regular file, too large, not
            UTF-8 TOML, or nested too deeply.
    """
    path = Path(path)
    try:
        check_input_file(path, f"{what} file", error, max_bytes=MAX_FILE_BYTES)
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except error as exc:
        message = str(exc)
        if message.endswith("no such file"):
            raise error(f"{path}: no such {what} file") from None
        raise
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not valid TOML (not UTF-8: {exc.reason})") from None
    except RecursionError:
        raise error(f"{path}: not valid TOML (nested too deeply)") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror})") from None


def apply_overrides(raw: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a file's data with `{"table.key": value}` set (tables made as needed).

    The result is still raw data: validate it as the file would be (`parse_job`, ...).
    A path through a list takes an index: `"surface.stiffness_regions[0].stiffness_N_per_m"`.

    Raises:
        SchemaError: A key path is empty, malformed, or runs through a value that is not a
            table (names the path).
    """
    data = copy.deepcopy(dict(raw))
    for dotted, value in overrides.items():
        if isinstance(value, float) and math.isnan(value):
            raise SchemaError(f"{dotted} = nan: an override must be a number, not nan")
        parts = _split(dotted)
        node: Any = data
        for i, part in enumerate(parts[:-1]):
            here = ".".join(str(p) for p in parts[: i + 1])
            if isinstance(part, int):
                if not isinstance(node, list) or not -len(node) <= part < len(node):
                    raise SchemaError(f"{dotted}: {here} is not a list element of the file")
                node = node[part]
                continue
            if not isinstance(node, dict):
                raise SchemaError(f"{dotted}: {here} is not inside a table")
            child = node.setdefault(part, {})
            if not isinstance(child, dict | list):
                raise SchemaError(f"{dotted}: {here} = {child!r} is a value, not a table")
            node = child
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or not -len(node) <= last < len(node):
                raise SchemaError(f"{dotted}: not a list element of the file")
        elif not isinstance(node, dict):
            raise SchemaError(f"{dotted}: not inside a table")
        node[last] = copy.deepcopy(value)
    return data


def _split(dotted: str) -> list[str | int]:
    if not isinstance(dotted, str) or not dotted or dotted.strip() != dotted:
        raise SchemaError(f"override key {dotted!r}: must be a dotted key path, e.g. 'path.laps'")
    parts: list[str | int] = []
    for piece in dotted.split("."):
        name, _, rest = piece.partition("[")
        if not name.replace("_", "a").isalnum():
            raise SchemaError(f"override key {dotted!r}: {piece!r} is not a key name")
        parts.append(name)
        while rest:
            index, close, rest = rest.partition("]")
            if not close or not index.isdigit() or (rest and not rest.startswith("[")):
                raise SchemaError(f"override key {dotted!r}: bad index in {piece!r}")
            parts.append(int(index))
            rest = rest[1:]
    return parts
