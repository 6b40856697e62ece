"""The job file's own tables: the polishing head, Preston's law, force, preview, and the rest.

Each is a frozen dataclass declared with `robot_description.schema.param`: the job schema and
its reference (`docs/schema.md`) derive from them, and their defaults live here only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from force_control import ForceSensorParams
from force_control.scenario import PLANT_MODELS, PlantTable, plant_model
from planner import Placement
from process.exceptions import JobError
from process.figuring.surface_map import TERMS
from process.tables import CSV_MAX_ROWS
from robot_description.schema import check_fields, param

__all__ = [
    "JOB_PLANT_MODEL",
    "FiguringTable",
    "ForceTable",
    "JobPlantTable",
    "JobTable",
    "MeshFileTable",
    "OutputTable",
    "PrestonParams",
    "PreviewTable",
    "RobotTable",
    "ToolParams",
]


@dataclass(frozen=True, kw_only=True)
class ToolParams:
    """The double-rotor planetary polishing head (paper Fig. 3).

    Attributes:
        pad_radius_m: Radius of the polishing pad [m].
        revolution_rpm: Speed of the revolution motor (the pad's centre about the tool axis)
            [rpm].
        rotation_rpm: Speed of the rotation motor (the pad about its own centre) [rpm].
        eccentricity_m: Distance between the two motors' axes (the eccentric block) [m].
    """

    pad_radius_m: float = param(0.020, "m", gt=0.0, le=0.2)
    revolution_rpm: float = param(60.0, "rpm", gt=0.0, le=1e4)
    rotation_rpm: float = param(300.0, "rpm", gt=0.0, le=1e4)
    eccentricity_m: float = param(0.010, "m", ge=0.0, le=0.2)

    def __post_init__(self) -> None:
        check_fields(self, JobError)


@dataclass(frozen=True, kw_only=True)
class PrestonParams:
    """Preston's removal law.

    Attributes:
        coefficient_m2_per_N: Preston's k_p, removal depth per pressure and sliding distance
            (ceria on glass: of the order of 1e-13) [m^2/N].
        grid_step_m: Spacing of the removal map [m].
    """

    coefficient_m2_per_N: float = param(1.0e-13, "m^2/N", gt=0.0, le=1e-9)
    grid_step_m: float = param(0.001, "m", ge=1e-4, le=0.01)

    def __post_init__(self) -> None:
        check_fields(self, JobError)


@dataclass(frozen=True, kw_only=True)
class JobTable:
    """`[job]`.

    Attributes:
        name: The job's name (default: the job file's name without its extension).
    """

    name: str = param("", max_length=200)


@dataclass(frozen=True, kw_only=True)
class RobotTable:
    """`[robot]`.

    Attributes:
        geometry: Robot geometry file, relative to the job file (default: the built-in robot,
            `robot_description/hybrid5.toml`).
    """

    geometry: str = param("", max_length=4096)


@dataclass(frozen=True, kw_only=True)
class MeshFileTable:
    """`[workpiece] kind = "mesh"`: any surface trimesh loads (STL, OBJ, PLY).

    Attributes:
        mesh_file: The mesh, relative to the job file; local frame z = outward normal.
        placement: Pose of the mesh's frame in the world frame.
    """

    kind: ClassVar[str] = "mesh"

    mesh_file: str = param(min_length=1, max_length=4096)
    placement: Placement = field(default_factory=Placement)


@dataclass(frozen=True, kw_only=True)
class ForceTable:
    """`[force]`: the setpoint along the path (the controller is `[force.controller]`).

    Attributes:
        force_N: The setpoint: a number, or a list with s_m (breakpoints along the path) [N].
        s_m: Arc lengths of the force_N breakpoints: from 0, not decreasing [m].
        nominal_piston_m: Piston position where the planned tip touches the nominal surface
            (default: mid-stroke) [m].
        sensor: The force sensor.
    """

    force_N: float | tuple[float, ...] = param(10.0, "N", ge=0.0, le=1e4, min_length=1)
    s_m: tuple[float, ...] = param((), "m", ge=0.0)
    nominal_piston_m: float | None = param(None, "m", gt=0.0, le=1.0)
    sensor: ForceSensorParams = field(default_factory=ForceSensorParams)


@dataclass(frozen=True, kw_only=True)
class OutputTable:
    """`[output]`: how the run's files are written.

    Attributes:
        csv_max_rows: The trajectory and force tables are CSV up to this many rows, else
            trajectory.parquet and force.parquet (same columns; a job of hours at 1 kHz has
            10^7 rows).
    """

    csv_max_rows: int = param(CSV_MAX_ROWS, "rows", ge=1, le=10**9)


@dataclass(frozen=True, kw_only=True)
class PreviewTable:
    """`[preview]`.

    Attributes:
        form_error_exaggeration: Draw the real surface with its deviation scaled by this
            (0: off) [-].
    """

    form_error_exaggeration: float = param(0.0, ge=0.0, le=1e5)


@dataclass(frozen=True, kw_only=True)
class JobPlantTable(PlantTable):
    """`[plant]` of a job: as in scenario files, but the nonlinear cylinder by default.

    Attributes:
        model: "nonlinear" (valve, chambers and friction), "stated" or "table_i".
    """

    model: str = param("nonlinear", choices=PLANT_MODELS)


JOB_PLANT_MODEL = plant_model(JobPlantTable, "JobPlant")
"""The schema of a job's `[plant]` table."""


@dataclass(frozen=True, kw_only=True)
class FiguringTable:
    """`[figuring]`: a measured surface map to correct; the feed then follows its dwell map.

    Attributes:
        measured_surface_file: The measured map, relative to the job file: 4D 4Sight `.h5`,
            Zygo `.datx`, MetroPro `.dat`, a CSV grid or `.npy` array of heights in metres.
        clear_aperture_radius_m: Radius of the disk, centred on the workpiece, to correct [m].
        pixel_size_m: Pixel pitch of the map; overrides the file's, and is required for CSV
            and `.npy` maps [m].
        rotation_rad: Turn of the map about the workpiece normal, from +u towards +v [rad].
        flip_v: Mirror the map's rows (v -> -v) before turning it.
        remove_terms: Terms fitted by least squares over the clear aperture and removed
            before the target is formed ("piston", "tilt", "power").
        apply_wedge: 4Sight `.h5` maps of optical path difference (`lut_type = "opd"`): multiply
            by the file's `wedge` (0.5 for a surface measured in reflection: the surface error
            is half the wavefront's); false keeps the file's values as heights.
        tif_file: A measured tool influence function (`tif.csv` columns du_m, dv_m,
            depth_rate_m_per_s_per_N), relative to the job file; empty: the Preston model of
            `[tool]` and `[preston]`.
        smoothing_cutoff_fraction: The dwell solver's smoothing corner: the dwell's gradient is
            penalised as much as the residual where the TIF passes this fraction (0: none) [-].
        max_iterations: The dwell solver's iteration limit.
        correction_pass: When the first plan's delivered dwell removes differently from the
            dwell map (by over a quarter of the map's residual RMS), solve the dwell once more
            for the error less that difference and plan again (one pass).
        preview_colouring: What the preview colours the workpiece by at first ("residual" or
            "initial_error"; the other is one click away in the viewer's scene tree).
    """

    measured_surface_file: str = param(min_length=1, max_length=4096)
    clear_aperture_radius_m: float = param(unit="m", gt=0.0, le=5.0)
    pixel_size_m: float | None = param(None, "m", gt=0.0, le=0.1)
    rotation_rad: float = param(0.0, "rad", ge=-10.0, le=10.0)
    flip_v: bool = param(False)
    remove_terms: tuple[str, ...] = param(("piston", "tilt"), choices=TERMS, max_length=3)
    apply_wedge: bool = param(True)
    tif_file: str = param("", max_length=4096)
    smoothing_cutoff_fraction: float = param(0.05, "-", ge=0.0, lt=1.0)
    max_iterations: int = param(600, "-", ge=1, le=100_000)
    correction_pass: bool = param(True)
    preview_colouring: str = param("residual", choices=("residual", "initial_error"))

    def __post_init__(self) -> None:
        check_fields(self, JobError)
