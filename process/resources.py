"""Resources a run will need, estimated from the validated job before anything is allocated.

A job can be valid key by key and still ask for more than the machine has: `laps = 10000`,
a feed of 1 um/s (36 GiB of servo samples), a 500 m workpiece (TiBs of removal grid), a day
of force scenario at 1 kHz. `estimate_job` / `estimate_scenario` turn the job into sample and
grid-cell counts, then bytes with per-sample and per-cell costs measured on this code
(`MEMORY_PER_SAMPLE_B`, ...); `check_budget` refuses (exit 2) beyond `--max-memory` with the
figure and the keys to change. The estimates are lower bounds (the planner slows down where a
limit binds, never speeds up): a refused job would certainly have been too big.

`check_output_room` does the same for the output folder (free space, `ulimit -f`) and
`check_input_file` for the job file itself (a regular file of sane size: `/dev/zero` or a
FIFO is refused before a byte is read).
"""

from __future__ import annotations

import itertools
import math
import os
import re
import resource
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from process.exceptions import ProcessError
from robot_description.schema.files import check_input_file as check_input_file_of_schema
from robot_description.schema.files import format_bytes as _size

__all__ = [
    "MAX_INPUT_FILE_BYTES",
    "MAX_PROGRAM_FILE_BYTES",
    "ResourceError",
    "ResourceEstimate",
    "check_budget",
    "check_input_file",
    "check_map_file",
    "check_map_pixels",
    "check_mesh_file",
    "check_output_room",
    "check_program_lines",
    "default_memory_budget",
    "estimate_job",
    "estimate_mesh_faces",
    "estimate_scenario",
    "memory_budget",
    "parse_memory",
    "use_memory_budget",
]

MAX_INPUT_FILE_BYTES = 4 * 2**20
"""Largest job, scenario or geometry file read [bytes] (the examples are ~2 kB)."""
MAX_PROGRAM_FILE_BYTES = 1 * 2**30
"""Largest motion program read back [bytes] (the default job's is 0.4 MB)."""
BASE_MEMORY_B = 280 * 2**20
"""Peak resident memory of a run without its samples and grid: the libraries, the robot,
the preview (fit: 297 MiB with the force kernels loaded from numba's cache; less, so that
the estimate stays a lower bound)."""
MEMORY_PER_SAMPLE_B = 450
"""Peak memory per servo sample of a run writing CSV tables. Measured peak RSS: the plate
385 MiB at 91 k samples, at a quarter of the feed 509 MiB at 333 k samples (the same grid):
537 B a sample."""
MEMORY_PER_SAMPLE_PARQUET_B = 350
"""The same for a run writing Parquet tables (more rows than `[output] csv_max_rows`): the
segment column stays codes, the tables go out in row groups. Measured: 437 and 541 MiB at
91 k and 333 k samples (430 B a sample; 373 B in a second series)."""
PARQUET_MEMORY_B = 60 * 2**20
"""What writing Parquet adds once: pyarrow itself (55 MiB) and its writer's buffers (the
plate job at two feeds: 32-52 MiB more than with CSV tables; 95 MiB in a second series)."""
MEMORY_PER_CELL_B = 200
"""Peak memory per removal grid cell: the plate 423 MiB at 213 k cells, at half the grid
step 553 MiB at 848 k cells (the same samples)."""
MEMORY_PER_TABLE_POINT_B = 120
"""The tool path's arc-length table (one point per 0.25 mm: uv, points, normals)."""
SCENARIO_BASE_MEMORY_B = 220 * 2**20
"""Peak memory of a force scenario without its samples (243 MiB measured at 6 k samples)."""
MEMORY_PER_SCENARIO_SAMPLE_B = 130
"""Force scenario per sample: 243 MiB at 6 k samples, 317 MiB at 600 k (measured)."""
OUTPUT_PER_SAMPLE_B = 100
"""trajectory + force tables per sample, a lower bound (CSV: 187 + 92 B/row measured; the
parquet tables of long jobs are smaller)."""
LARGEST_FILE_PER_SAMPLE_B = 60
"""The largest single file per sample, a lower bound (trajectory.csv is 187 B/row)."""
OUTPUT_PER_CELL_B = 20
"""removal.csv per grid cell, a lower bound (28 B per cell inside the aperture measured)."""
OUTPUT_FIXED_B = 4 * 2**20
"""preview.html and the PNGs, a lower bound (4.4 MB + 0.3 MB on the default job)."""
MEMORY_PER_MESH_FACE_B = 400
"""Peak memory per triangle of a mesh file, loaded and ray-cast (trimesh: vertices, faces,
normals, the ray tree). Measured from 200 k to 800 k triangles: 560 B (STL), 520 B (PLY),
460 B (OBJ) more per added triangle."""
MESH_FILE_BYTES_PER_FACE_MAX = {".obj": 256}
"""Most bytes a triangle takes in a text mesh file, by suffix (else 512 B: an ASCII STL facet
with full-precision numbers is ~280 B, indented ~400 B; an OBJ face ~40 B with its share of
the vertices, ~200 B with normals and texture coordinates): size / this is a lower bound of
its triangles."""
MESH_HEADER_BYTES = 4096
MAP_MEMORY_PER_FILE_BYTE = {".csv": 4}
"""Peak memory of reading a measured map per byte of its file, a lower bound: a CSV grid
9.1 B (numpy's genfromtxt), a .npy 2.1 B measured; binary formats (.npy, .h5, .datx, .dat:
float32 or compressed on disk, float64 in memory) at least 1 B."""
MAP_MEMORY_PER_PIXEL_B = 16
"""Peak memory per pixel of reading and placing a map, a lower bound: its heights as float64
and the placed copy (12 000 x 12 000 float32 pixels in a 1 MB gzip file read in 57 s)."""
TRANSFER_S = 10.0
"""Approach and retract: at least this long [s] (10 s on the default job)."""
TABLE_STEP_M = 2.5e-4
MAX_COUNT = 10**18
"""Counts (samples, program lines) are capped here: a job of a feed of 5e-324 m/s has an
infinite duration, and its lower bound is still a refusal (no machine holds 1e18 samples)."""


class ResourceError(ProcessError, ValueError):
    """The job asks for more than the budget: bad input (exit 2), found before any work."""


@dataclass(frozen=True)
class ResourceEstimate:
    """What a run will at least need.

    Attributes:
        samples: Servo (or simulation) samples.
        grid_cells: Removal grid cells.
        memory_bytes: Peak memory [bytes].
        output_bytes: All its files together [bytes].
        largest_file_bytes: Its largest file [bytes].
        drivers: Per figure, the keys that set it (for the message).
    """

    samples: int
    grid_cells: int
    memory_bytes: int
    output_bytes: int
    largest_file_bytes: int
    drivers: str


def parse_memory(text: str) -> int:
    """'8G', '512MiB', '1.5e9' -> bytes.

    Raises:
        ValueError: Not a positive size.
    """
    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)(i?B?)\s*", text)
    if not match:
        raise ValueError(
            f"--max-memory {text!r}: must be a size in bytes, e.g. 8G, 512M, 2e9 (1024-based)"
        )
    value = float(match.group(1)) * 1024 ** " KMGT".index(match.group(2).upper() or " ")
    if not (math.isfinite(value) and value >= 2**20):
        raise ValueError(f"--max-memory {text!r}: must be at least 1M [bytes]")
    return int(value)


def _machine_memory() -> int:
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    try:  # a container's limit (cgroup v2)
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            total = min(total, int(limit))
    except OSError:
        pass
    return total


def default_memory_budget() -> int:
    """Half of this machine's (or container's) memory [bytes]."""
    return _machine_memory() // 2


def _path_length_m(job: Any) -> float | None:
    """Planar length of the job's path [m] (segments only: nothing sampled), of any kind."""
    try:
        return float(job.path.build_planar(job.workpiece).length)
    except (TypeError, AttributeError, ValueError):
        return None


FIGURING_FLOOR_PERCENTILE = 1.0
"""The figuring estimate's floor: the error's value at this percentile over the aperture."""


def _figuring_duration_s(job: Any, length_m: float) -> float | None:
    """Least polishing time of a figuring job [s] (None: not one), before its dwell is solved.

    The feed follows the dwell map, not planner.feed_m_s, so two bounds stand in: the path at
    planner.feed_max_m_s, and the removal's volume. The dwell map removes the error down to
    its lowest point plus a uniform extra; the tool removes F V per second (V: the TIF's
    volume rate per newton), part of it outside the aperture. So T >= the integral over the
    aperture of (z - z_floor) / (F V), with z_floor the error's 1st percentile (the solver's
    smoothing may leave the deepest pits; 4D example: 4 753 s, the map asks 6 978 s).
    """
    setup = getattr(job, "figuring", None)
    if setup is None:
        return None
    import numpy as np

    surface = setup.surface
    z = surface.error_m[surface.aperture]
    floor = float(np.percentile(z, FIGURING_FLOOR_PERCENTILE))
    volume = float(np.sum(z - floor)) * surface.step_m**2
    rate = setup.force_N * setup.tif.volume_rate_m3_per_s_per_N
    return max(length_m / job.planner.feed_max_m_s, volume / rate)


def _count(value: float) -> int:
    """ceil(value), at most `MAX_COUNT` (an infinite or astronomic figure stays a number)."""
    return math.ceil(min(value, MAX_COUNT))


def estimate_job(job: Any) -> ResourceEstimate:
    """Samples, grid cells, memory and output size of `polishplan run` on `job`."""
    length = _path_length_m(job) or 0.0
    limits = job.planner
    rests = getattr(job.path, "passes", 1) if getattr(job.path, "rest_between_passes", 0) else 0
    rest_s = 2.0 * rests  # a stop and a start per rest point, at least
    figuring_s = _figuring_duration_s(job, length)
    polish_s = length / limits.feed_m_s if figuring_s is None else figuring_s
    duration = polish_s + TRANSFER_S + rest_s
    samples = _count(duration * limits.servo_rate_hz)
    rate_text = f"x planner.servo_rate_hz = {limits.servo_rate_hz:g} Hz"
    sample_text = (
        f"{samples:,} servo samples (path {length:.4g} m / planner.feed_m_s = "
        f"{limits.feed_m_s:g} m/s, {rate_text}; path.laps, path.passes)"
        if figuring_s is None
        else f"{samples:,} servo samples (at least {polish_s:.4g} s of figuring dwell: the "
        "measured error's volume over the aperture / the TIF's volume rate at the contact "
        f"force, or the path at planner.feed_max_m_s; {rate_text})"
    )
    half = job.workpiece.aperture_radius_m + job.tool.pad_radius_m + job.tool.eccentricity_m
    cells = math.ceil(2.0 * half / job.preston.grid_step_m + 1.0) ** 2
    table = length / TABLE_STEP_M
    faces = 0  # the triangles of the meshes the run holds
    for piece in (job.workpiece, getattr(job.surface, "real_mesh", None)):
        mesh: Any = getattr(piece, "mesh", None)
        faces += len(mesh.faces) if hasattr(mesh, "faces") else 0
    output = getattr(job, "output", None)
    parquet = output is not None and samples > output.csv_max_rows
    memory = (
        BASE_MEMORY_B
        + (PARQUET_MEMORY_B + samples * MEMORY_PER_SAMPLE_PARQUET_B if parquet else 0)
        + (0 if parquet else samples * MEMORY_PER_SAMPLE_B)
        + cells * MEMORY_PER_CELL_B
        + table * MEMORY_PER_TABLE_POINT_B
        + faces * MEMORY_PER_MESH_FACE_B
    )
    return ResourceEstimate(
        samples=samples,
        grid_cells=cells,
        memory_bytes=int(memory),
        output_bytes=int(
            OUTPUT_FIXED_B + samples * OUTPUT_PER_SAMPLE_B + cells * OUTPUT_PER_CELL_B
        ),
        largest_file_bytes=int(samples * LARGEST_FILE_PER_SAMPLE_B),
        drivers=(
            sample_text + ", "
            f"{cells:,} removal grid cells (workpiece size / preston.grid_step_m = "
            f"{job.preston.grid_step_m:g} m)"
            + (f", {faces:,} mesh triangles (workpiece.mesh_file)" if faces else "")
        ),
    )


def check_program_lines(job: Any) -> None:
    """Refuse a job whose program cannot fit `export.lines_per_program`, before any work.

    A lower bound of the lines the export needs: the longest stretch between rest points of
    the polishing path takes at least its length / the highest feed, and a move line covers
    at most one segment time (`export.segment_rule = "fixed"`: `export.segment_time_ms`;
    "longest": the dialect's maximum, 4 096 ms). The exporter checks the real count. It
    holds because the tool comes to rest only at the path's rest points and its ends: every
    path kind is tangent-continuous (G2-blended), so the feed never drops to zero between.

    Raises:
        ResourceError: The same advice as the exporter's, with the figures.
    """
    from process.dialects import DIALECTS

    export = job.export
    if export.mode != "program":
        return
    try:
        planar = job.path.build_planar(job.workpiece)
    except (TypeError, AttributeError, ValueError):
        return  # the planner will say what is wrong with the path
    cuts = [0.0, *planar.rest_points.tolist(), planar.length]
    stretch_m = max(b - a for a, b in itertools.pairwise(cuts))
    feed = job.planner.feed_m_s
    if getattr(job, "figuring", None) is not None:  # its feed follows the dwell map, up to
        feed = max(feed, job.planner.feed_max_m_s)
    longest = export.segment_rule == "longest"
    step_ms = DIALECTS[export.dialect].max_segment_ms if longest else export.segment_time_ms
    lines = _count(stretch_m / feed * 1e3 / step_ms)
    if lines > export.lines_per_program:
        raise ResourceError(
            f"export.lines_per_program = {export.lines_per_program}: a stretch of "
            f"{stretch_m:.4g} m between rest points at planner.feed_m_s = {feed:g} m/s needs at "
            f"least {lines:,} lines of {step_ms:g} ms (export.segment_rule = "
            f'"{export.segment_rule}"); raise it, set export.mode = "rotary" to stream the job '
            "through the rotary buffer, or set path.rest_between_passes = true for a rest point "
            "(and a program split) after every pass"
        )


def estimate_scenario(scenario: Any) -> ResourceEstimate:
    """Samples, memory and output size of `polishplan force` on `scenario`."""
    rate = scenario.controller.rate_hz
    samples = math.ceil(scenario.duration_s * rate) + 1
    return ResourceEstimate(
        samples=samples,
        grid_cells=0,
        memory_bytes=int(SCENARIO_BASE_MEMORY_B + samples * MEMORY_PER_SCENARIO_SAMPLE_B),
        output_bytes=int(samples * OUTPUT_PER_SAMPLE_B / 2),
        largest_file_bytes=int(samples * LARGEST_FILE_PER_SAMPLE_B / 2),
        drivers=(
            f"{samples:,} samples (duration_s = {scenario.duration_s:g} s x the controller's "
            f"rate {rate:g} Hz)"
        ),
    )


def check_budget(estimate: ResourceEstimate, budget_bytes: int) -> None:
    """Refuse a run whose estimate exceeds `budget_bytes`.

    Raises:
        ResourceError: With the figure, the budget and the keys that set it.
    """
    if estimate.memory_bytes > budget_bytes:
        raise ResourceError(
            f"the run would need at least {_size(estimate.memory_bytes)} of memory, over the "
            f"budget of {_size(budget_bytes)} (--max-memory): {estimate.drivers}; shorten or "
            "coarsen the job, or raise --max-memory"
        )


def check_output_room(estimate: ResourceEstimate, folder: Path) -> None:
    """Refuse a run whose files cannot fit: the filesystem's free space, `ulimit -f`.

    Raises:
        ResourceError: With the sizes.
    """
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and estimate.largest_file_bytes > soft:
        raise ResourceError(
            f"the run's largest file would be about {_size(estimate.largest_file_bytes)}, over "
            f"this process's file-size limit of {_size(soft)} (ulimit -f): {estimate.drivers}"
        )
    probe = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if probe is None:
        return
    try:
        info = os.statvfs(probe)
    except OSError:
        return
    free = info.f_bavail * info.f_frsize
    if estimate.output_bytes > free:
        raise ResourceError(
            f"the run's files would take about {_size(estimate.output_bytes)}, but {probe} has "
            f"{_size(free)} free: {estimate.drivers}"
        )


def check_input_file(path: str | Path, what: str, max_bytes: int = MAX_INPUT_FILE_BYTES) -> None:
    """Refuse before reading what is not a regular file of at most `max_bytes`.

    The schema's check (`robot_description.schema.files.check_input_file`) with this
    module's error; a missing file is left to the loader's own message.

    Raises:
        ResourceError: A device, a FIFO, a folder, a huge file.
    """
    check_input_file_of_schema(path, what, ResourceError, max_bytes=max_bytes, missing_ok=True)


_BUDGET: ContextVar[int | None] = ContextVar("polishplan_memory_budget", default=None)


def memory_budget() -> int:
    """The memory budget in force: `--max-memory` (`use_memory_budget`), else the default."""
    budget = _BUDGET.get()
    return default_memory_budget() if budget is None else budget


@contextmanager
def use_memory_budget(budget_bytes: int) -> Iterator[None]:
    """Within the block, `memory_budget()` is `budget_bytes` (the CLI's --max-memory).

    The loaders of the files a job names (meshes, the measured map) check against it.
    """
    token = _BUDGET.set(budget_bytes)
    try:
        yield
    finally:
        _BUDGET.reset(token)


def estimate_mesh_faces(path: str | Path) -> int:
    """Triangles a mesh file holds, a lower bound, from its header or its size (not loaded).

    Binary STL: the count in its header; PLY: its `element face` line; anything else (ASCII
    STL, OBJ, ...): the file's size / the most bytes a triangle takes there
    (`MESH_FILE_BYTES_PER_FACE_MAX`).
    """
    path = Path(path)
    size = path.stat().st_size
    with path.open("rb") as stream:
        head = stream.read(MESH_HEADER_BYTES)
    suffix = path.suffix.lower()
    if suffix == ".stl" and len(head) >= 84:  # binary: 84 + 50 B a triangle, exactly
        count = int.from_bytes(head[80:84], "little")
        if 84 + 50 * count == size:
            return count
    if suffix == ".ply" and head.startswith(b"ply"):
        match = re.search(rb"\nelement\s+face\s+(\d+)", head)
        if match:
            return int(match.group(1))
    return size // MESH_FILE_BYTES_PER_FACE_MAX.get(suffix, 512)


def check_mesh_file(path: str | Path, key: str, error: type[ValueError] = ResourceError) -> int:
    """Refuse a mesh file whose loading would exceed the memory budget in force.

    Returns the estimated triangle count.

    Raises:
        error: With the file, its triangles, the figure and the budget.
    """
    faces = estimate_mesh_faces(path)
    need = BASE_MEMORY_B + faces * MEMORY_PER_MESH_FACE_B
    budget = memory_budget()
    if need > budget:
        raise error(
            f"{key} = {str(path)[:200]!r}: {faces:,} triangles or more would need at least "
            f"{_size(need)} of memory, over the budget of {_size(budget)} (--max-memory); "
            "decimate the mesh or raise --max-memory"
        )
    return faces


def check_map_pixels(pixels: int, what: str, error: type[ValueError] = ResourceError) -> None:
    """Refuse a map of `pixels` heights whose reading would exceed the memory budget in force.

    For formats that store the map compressed (HDF5): the file's size says nothing then.

    Raises:
        error: With the pixel count, the figure and the budget.
    """
    need = BASE_MEMORY_B + pixels * MAP_MEMORY_PER_PIXEL_B
    budget = memory_budget()
    if need > budget:
        raise error(
            f"{what}: a map of {pixels:,} pixels would need at least {_size(need)} of memory "
            f"to read and place, over the budget of {_size(budget)} (--max-memory); resample "
            "the map or raise --max-memory"
        )


def check_map_file(path: str | Path, key: str, error: type[ValueError] = ResourceError) -> None:
    """Refuse a measured-surface map whose reading would exceed the memory budget in force.

    Raises:
        error: With the file, its size, the figure and the budget.
    """
    path = Path(path)
    size = path.stat().st_size
    factor = MAP_MEMORY_PER_FILE_BYTE.get(path.suffix.lower(), 1)
    need = BASE_MEMORY_B + size * factor
    budget = memory_budget()
    if need > budget:
        raise error(
            f"{key} = {str(path)[:200]!r}: a {_size(size)} map would need at least "
            f"{_size(need)} of memory to read, over the budget of {_size(budget)} "
            "(--max-memory); resample the map or raise --max-memory"
        )
