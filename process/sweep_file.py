"""Sweep files: a job over a grid or seeded random draws of its parameters.

Schema (unknown keys are errors):

    [sweep]
    job = "aluminium_plate.toml"   # the base job, relative to the sweep file (required)
    cases = 200                    # that many seeded random draws; omitted: the full grid
    seed = 0                       # the draws' seed (default 0)
    keep = "report"                # per-case files: "report" (none, the default) or "all"
                                   # (every case's run folder); a one-element list also works
    [parameters]                   # job-file key paths, each one of:
    "surface.stiffness_N_per_m" = { grid = [3000.0, 10000.0, 30000.0] }   # these values
    "surface.height_offset_m"   = { uniform = [-0.0005, 0.0005] }         # uniform in [lo, hi]
    "surface.stiffness_N_per_m" = { log_uniform = [1e3, 1e5] }            # log-uniform, lo > 0
    "force.sensor.seed"         = { range = [0, 20] }                     # integers lo..hi-1

A key path names a key of the job file, tables separated by dots; `name[i]` picks the i-th
table of an array of tables (`surface.stiffness_regions[0].stiffness_N_per_m`). Random draws are
made case by case from one `numpy.random.Generator(seed)` (a grid parameter draws one of its
values, a range one of its integers), so case i has the same parameters whatever the number of
cases after it. Every case is the base job with its values set, validated by the job loader
before anything runs; a case is identified by a hash of the base job file and its values.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from process.exceptions import JobError, SweepError
from process.job import Job, parse_job, parse_job_with_overrides
from robot_description.schema.files import MAX_FILE_BYTES, read_toml
from robot_description.schema.files import apply_overrides as schema_apply_overrides

__all__ = [
    "KEEP_CHOICES",
    "PLAN_INDEPENDENT_TABLES",
    "Parameter",
    "Sweep",
    "SweepCase",
    "apply_overrides",
    "build_case_job",
    "load_sweep",
]

KEEP_CHOICES = ("report", "all")
PLAN_INDEPENDENT_TABLES = frozenset({"job", "force", "surface", "export", "preview"})
"""Job tables the trajectory does not depend on: cases that differ only there share one plan."""

KINDS = ("grid", "uniform", "log_uniform", "range")
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Parameter:
    """One swept key path and how its values are chosen."""

    key: str
    kind: str
    values: Sequence[Any]
    """grid: the values; uniform, log_uniform: (lo, hi); range: the integers (a `range`)."""


@dataclass(frozen=True, eq=False)
class SweepCase:
    """One case: the base job with `values` set.

    Attributes:
        index: Position in the sweep (0-based).
        values: Key path -> value, in the sweep file's order.
        case_hash: sha256 of the base job file's bytes and the values (resume identity).
        data: The job file's TOML data with the values set.
        plan_key: Hash of the tables the trajectory depends on (equal keys: one plan).
    """

    index: int
    values: dict[str, Any]
    case_hash: str
    data: dict[str, Any]
    plan_key: str


@dataclass(frozen=True, eq=False)
class Sweep:
    """A validated sweep file."""

    source: str
    job_path: Path
    seed: int
    random: bool
    keep: str
    parameters: tuple[Parameter, ...]
    cases: tuple[SweepCase, ...]

    def job(self, case: SweepCase) -> Job:
        """The validated job of one case."""
        return build_case_job(case.data, self.job_path)


def build_case_job(data: dict[str, Any], job_path: Path) -> Job:
    """parse_job on a case's data (the base job's file and folder as source and base)."""
    return parse_job(data, str(job_path), job_path.parent)


def apply_overrides(data: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of a job's TOML data with each dotted key path set to its value.

    The schema layer's `apply_overrides` (`name[i]` indexes arrays of tables; missing tables
    are created and the job loader then rejects unknown keys), its errors as `SweepError`.
    """
    try:
        return schema_apply_overrides(data, values)
    except ValueError as exc:
        raise SweepError(f"parameters.{exc}") from exc


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha256(*parts: str | bytes) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part if isinstance(part, bytes) else part.encode())
        digest.update(b"\0")
    return digest.hexdigest()


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _parameter(key: Any, spec: Any) -> Parameter:
    where = f"parameters.{key!r}"
    parts = str(key).split(".")
    if not all(_KEY.match(p) or _INDEXED.match(p) for p in parts) or len(parts) < 2:
        raise SweepError(
            f"{where}: not a key path (tables and key joined by dots, e.g. "
            "'surface.stiffness_N_per_m')"
        )
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in KINDS:
        raise SweepError(
            f"{where} = {spec!r}: must be a table with one of {list(KINDS)} "
            "(e.g. {{ grid = [1.0, 2.0] }})"
        )
    kind, values = next(iter(spec.items()))
    if not isinstance(values, list) or not values:
        raise SweepError(f"{where}.{kind} = {values!r}: must be a non-empty list")
    try:
        _canonical(values)
    except (ValueError, TypeError) as exc:
        raise SweepError(
            f"{where}.{kind} = {values!r}: must hold finite numbers, strings, booleans, lists "
            "or tables (no nan, inf or dates)"
        ) from exc
    if kind == "grid":
        return Parameter(key, kind, tuple(values))
    if len(values) != 2 or not all(_number(v) for v in values):
        raise SweepError(f"{where}.{kind} = {values!r}: must be two finite numbers [lo, hi]")
    lo, hi = values
    if kind == "range":
        if not all(isinstance(v, int) for v in values) or not 0 < hi - lo < 2**63:
            raise SweepError(
                f"{where}.range = {values!r}: must be two integers [lo, hi] with hi > lo, "
                "less than 2**63 apart (the integers lo .. hi - 1)"
            )
        # Kept as a range: [0, 10**12] as a tuple was 8 TB (out of memory before any check).
        return Parameter(key, kind, range(lo, hi))
    if not hi > lo:
        raise SweepError(f"{where}.{kind} = {values!r}: must have hi > lo")
    if kind == "log_uniform" and not lo > 0:
        raise SweepError(f"{where}.log_uniform = {values!r}: must have lo > 0")
    return Parameter(key, kind, (float(lo), float(hi)))


def _draw(parameter: Parameter, rng: np.random.Generator) -> Any:
    if parameter.kind in ("grid", "range"):
        return parameter.values[int(rng.integers(_count(parameter)))]
    lo, hi = parameter.values
    u = float(rng.random())
    if parameter.kind == "uniform":
        return lo + (hi - lo) * u
    return float(math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * u))


def _count(parameter: Parameter) -> int:
    """How many values a grid or range parameter has (len() of a range over 2**63 fails)."""
    values = parameter.values
    return values.stop - values.start if isinstance(values, range) else len(values)


def _case_values(
    parameters: tuple[Parameter, ...], cases: int | None, seed: int, max_cases: int
) -> list[dict[str, Any]]:
    if cases is None:
        for p in parameters:
            if p.kind in ("uniform", "log_uniform"):
                raise SweepError(
                    f"parameters.{p.key!r}: {p.kind} draws need [sweep] cases (the full grid "
                    "is only for grid and range parameters)"
                )
        total = math.prod(_count(p) for p in parameters)
        if total > max_cases:  # counted before a case is made (10**9 of them ran out of memory)
            sizes = " x ".join(f"{_count(p):,} ({p.key})" for p in parameters)
            raise SweepError(
                f"the full grid has {total:,} cases ({sizes}): more than {max_cases:,}; "
                "narrow it, or set [sweep] cases for that many random draws"
            )
        combos = itertools.product(*(p.values for p in parameters))
        return [dict(zip((p.key for p in parameters), combo, strict=True)) for combo in combos]
    rng = np.random.default_rng(seed)
    return [{p.key: _draw(p, rng) for p in parameters} for _ in range(cases)]


def _settings(table: Any) -> tuple[str, int | None, int, str]:
    if not isinstance(table, dict):
        raise SweepError("[sweep]: missing (it names the base job: job = 'FILE.toml')")
    unknown = sorted(set(table) - {"job", "cases", "seed", "keep"})
    if unknown:
        raise SweepError(f"sweep.{unknown[0]}: unknown key (allowed: cases, job, keep, seed)")
    job = table.get("job")
    if not isinstance(job, str) or not job:
        raise SweepError(f"sweep.job = {job!r}: must name the base job file (TOML)")
    cases = table.get("cases")
    if cases is not None and (
        isinstance(cases, bool) or not isinstance(cases, int) or not 1 <= cases <= 1_000_000
    ):
        raise SweepError(f"sweep.cases = {cases!r}: must be an integer in [1, 1000000]")
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"sweep.seed = {seed!r}: must be an integer >= 0")
    keep = table.get("keep", "report")
    if isinstance(keep, list) and len(keep) == 1:
        keep = keep[0]
    if keep not in KEEP_CHOICES:
        raise SweepError(f"sweep.keep = {keep!r}: must be one of {list(KEEP_CHOICES)}")
    return job, cases, seed, keep


def load_sweep(path: str | Path, max_cases: int = 1_000_000) -> Sweep:
    """Read a sweep file and validate every case's job.

    Raises:
        SweepError: The message starts with the file and names the key, the value and what
            is allowed; for a case that does not validate, also the case and its values.
    """
    path = Path(path)
    # A device, a pipe, a folder or a huge file is refused before anything is read.
    data = read_toml(path, "sweep", SweepError)
    try:
        return _build_sweep(path, data, max_cases)
    except (SweepError, JobError) as exc:
        raise SweepError(f"{path}: {exc}") from exc


def _build_sweep(path: Path, data: dict[str, Any], max_cases: int) -> Sweep:
    unknown = sorted(set(data) - {"sweep", "parameters"})
    if unknown:
        raise SweepError(f"{unknown[0]}: unknown table (allowed: parameters, sweep)")
    job_name, cases, seed, keep = _settings(data.get("sweep"))
    job_path = (path.parent / job_name).resolve()
    if job_path.exists() and not job_path.is_file():
        raise SweepError(
            f"sweep.job = {job_name!r}: {job_path} is not a regular file (a folder, a device "
            "or a pipe?)"
        )
    if job_path.is_file() and job_path.stat().st_size > MAX_FILE_BYTES:
        raise SweepError(
            f"sweep.job = {job_name!r}: {job_path} is larger than {MAX_FILE_BYTES} bytes; "
            "not a job file"
        )
    try:
        job_bytes = job_path.read_bytes()
        base = tomllib.loads(job_bytes.decode())
    except OSError as exc:
        raise SweepError(f"sweep.job = {job_name!r}: cannot read {job_path} ({exc})") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SweepError(f"sweep.job = {job_name!r}: {job_path} is not valid TOML: {exc}") from exc
    table = data.get("parameters")
    if not isinstance(table, dict) or not table:
        raise SweepError("[parameters]: missing or empty (at least one job-file key path)")
    parameters = tuple(_parameter(key, spec) for key, spec in table.items())
    all_values = _case_values(parameters, cases, seed, max_cases)
    job_hash = _sha256(job_bytes)
    built = []
    for index, values in enumerate(all_values):
        try:
            case_data = apply_overrides(base, values)
            parse_job_with_overrides(base, values, source=str(job_path), base=job_path.parent)
            planning = {k: v for k, v in case_data.items() if k not in PLAN_INDEPENDENT_TABLES}
            plan_key = _sha256(job_hash, _canonical(planning))
            case_hash = _sha256(job_hash, _canonical(values))
        except (JobError, SweepError, ValueError, TypeError) as exc:
            raise SweepError(f"case {index} ({_canonical(values)}): {exc}") from exc
        built.append(SweepCase(index, values, case_hash[:16], case_data, plan_key[:16]))
    return Sweep(
        source=str(path),
        job_path=job_path,
        seed=seed,
        random=cases is not None,
        keep=keep,
        parameters=parameters,
        cases=tuple(built),
    )
