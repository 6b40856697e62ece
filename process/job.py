"""Job files: one TOML file describes a polishing job; read here, and only here.

The file's tables are the parameter dataclasses of the packages (`PlannerLimits`, the path
kinds of `planner.paths`, the workpieces, `ControllerConfig` and its parts, `ExportSettings`,
`SurfaceModel`, ...) and the job's own (`process.job_tables`). The schema (`JOB_MODEL`)
derives from them, so a field added to one of them is a key at once; `docs/schema.md` is
generated from it (`python -m process.schema_reference`). Unknown keys are errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from force_control import (
    ControllerConfig,
    LinearPlant,
    NonlinearPlantParams,
    build_controller,
    controller_model,
    parse_plant,
)
from planner import (
    PATH_KINDS,
    FlatPlate,
    MeshWorkpiece,
    PathParams,
    PlannerError,
    PlannerLimits,
    SphericalMirror,
    Workpiece,
)
from process.exceptions import JobError
from process.figuring.exceptions import FiguringError
from process.figuring.setup import FiguringSetup, build_figuring_setup
from process.job_tables import (
    JOB_PLANT_MODEL,
    FiguringTable,
    ForceTable,
    JobPlantTable,
    JobTable,
    MeshFileTable,
    OutputTable,
    PrestonParams,
    PreviewTable,
    RobotTable,
    ToolParams,
)
from process.motion_program import ExportSettings
from process.resources import check_mesh_file
from process.surface_model import StiffnessRegion, SurfaceModel
from robot_description import RobotGeometry, load_geometry
from robot_description.schema.files import apply_overrides, check_input_file, read_toml
from robot_description.schema.models import (
    FieldInfo,
    Spec,
    build_dataclass,
    compose,
    key_info,
    model_for,
    table,
    tagged_union,
    validate,
)

__all__ = [
    "DEFAULT_JOB_PATH",
    "JOB_MODEL",
    "Job",
    "PrestonParams",
    "StiffnessRegion",
    "SurfaceModel",
    "ToolParams",
    "describe_job_key",
    "load_job",
    "load_job_data",
    "parse_job",
    "parse_job_with_overrides",
]

DEFAULT_JOB_PATH = Path(__file__).resolve().parents[1] / "examples" / "aluminium_plate.toml"

WORKPIECE_KINDS: dict[str, type] = {"plate": FlatPlate, "mirror": SphericalMirror}
WORKPIECE_KINDS[MeshFileTable.kind] = MeshFileTable


@dataclass(frozen=True, kw_only=True, eq=False)
class Job:
    """A validated job (SI units)."""

    name: str
    source: str
    geometry: RobotGeometry
    geometry_path: str | None
    workpiece: Workpiece
    path: PathParams
    planner: PlannerLimits
    controller: ControllerConfig
    plant: LinearPlant | NonlinearPlantParams
    force_s_m: np.ndarray
    force_N: np.ndarray
    nominal_piston_m: float
    surface: SurfaceModel = field(default_factory=SurfaceModel)
    tool: ToolParams = field(default_factory=lambda: ToolParams())
    export: ExportSettings = field(default_factory=ExportSettings)
    preston: PrestonParams = field(default_factory=PrestonParams)
    preview_form_exaggeration: float = 0.0
    figuring: FiguringSetup | None = None
    output: OutputTable = field(default_factory=OutputTable)


def _variants(kinds: dict[str, type], doc: str, base: type) -> tuple[Any, FieldInfo]:
    models = {kind: model_for(cls) for kind, cls in kinds.items()}
    return tagged_union(models, default=next(iter(kinds))), FieldInfo(base, Spec(), models, doc)


def _force_model() -> type[BaseModel]:
    controller = controller_model(with_rate=False)
    extra = {
        "controller": (
            (controller | None, None),
            FieldInfo(ControllerConfig, Spec(), controller, "The force controller."),
        )
    }
    return model_for(ForceTable, extra=extra, name="Force")


def _surface_model() -> type[BaseModel]:
    mesh_file = (
        (str | None, None),
        FieldInfo(str, Spec(max_length=4096), None, "The real surface as a second mesh file."),
    )
    return model_for(SurfaceModel, extra={"real_mesh_file": mesh_file}, name="Surface")


JOB_MODEL = compose(
    "JobFile",
    {
        "job": table(JobTable, "The job."),
        "robot": table(RobotTable, "The robot."),
        "workpiece": _variants(WORKPIECE_KINDS, "The workpiece, by `kind`.", Workpiece),
        "path": _variants(dict(PATH_KINDS), "The tool path, by `kind`.", PathParams),
        "planner": table(PlannerLimits, "Feed, servo rate, approach, tolerances."),
        "plant": table(
            JobPlantTable, "The cylinder simulated (default: nonlinear).", JOB_PLANT_MODEL
        ),
        "force": table(ForceTable, "The force setpoint and controller.", _force_model()),
        "surface": table(SurfaceModel, "The real surface the tool meets.", _surface_model()),
        "tool": table(ToolParams, "The polishing head."),
        "preston": table(PrestonParams, "The removal law."),
        "export": table(ExportSettings, "The motion program."),
        "preview": table(PreviewTable, "The preview."),
        "figuring": table(FiguringTable, "A measured map to correct (deterministic figuring)."),
        "output": table(OutputTable, "How the run's files are written."),
    },
)
"""The schema of a job file."""


def _build(cls: type, model: BaseModel | None, key: str, **given: Any) -> Any:
    if model is None:
        return cls(**given)
    return build_dataclass(cls, model, key, error=JobError, given=given, skip=("kind",))


def _workpiece(model: BaseModel | None, base: Path) -> Workpiece:
    if model is None:
        return FlatPlate()
    if not isinstance(model, model_for(MeshFileTable)):
        return _build(WORKPIECE_KINDS[model.kind], model, "workpiece")  # type: ignore[attr-defined]
    mesh = _build(MeshFileTable, model, "workpiece")
    path = check_input_file(base / mesh.mesh_file, "workpiece.mesh_file", JobError)
    check_mesh_file(path, "workpiece.mesh_file", JobError)  # before trimesh loads it
    try:
        return MeshWorkpiece.load(path, mesh.placement)
    except PlannerError as exc:
        raise JobError(f"workpiece.mesh_file: {exc}") from exc


def _force_profile(force: ForceTable) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(force.force_N, tuple):
        if len(force.s_m) != len(force.force_N):
            raise JobError(
                f"force.s_m = {list(force.s_m)}: must be a list as long as force.force_N "
                f"({len(force.force_N)} breakpoints) [m]"
            )
        s = np.asarray(force.s_m, dtype=float)
        if s[0] != 0.0 or np.any(np.diff(s) < 0):
            raise JobError(f"force.s_m = {list(force.s_m)}: must start at 0 and not decrease [m]")
        return s, np.asarray(force.force_N, dtype=float)
    if force.s_m:
        raise JobError(f"force.s_m = {list(force.s_m)}: only with a list force.force_N [m]")
    return np.array([0.0]), np.array([float(force.force_N)])


def _controller(
    model: BaseModel | None, force: ForceTable, rate_hz: float, design_model: LinearPlant
) -> tuple[ControllerConfig, float]:
    """The controller (designed on `design_model`), and the nominal piston position [m]."""
    table_model = getattr(model, "controller", None) if model is not None else None
    stroke = ControllerConfig().stroke_m
    if table_model is not None and "stroke_m" in table_model.model_fields_set:
        stroke = table_model.stroke_m
    nominal = 0.5 * stroke if force.nominal_piston_m is None else force.nominal_piston_m
    if not 0.0 < nominal < stroke:
        raise JobError(
            f"force.nominal_piston_m = {nominal!r}: must be in (0, {stroke:g}) "
            "(force.controller.stroke_m) [m]"
        )
    try:
        controller = build_controller(
            table_model,
            "force.controller",
            sensor=force.sensor,
            model=design_model,
            rate_hz=rate_hz,
            # Until contact, the controller expects the surface where the plan puts it.
            adaptive_defaults={"initial_position_m": float(nominal)},
        )
    except ValueError as exc:  # the controller runs at the servo rate: name the job's key
        message = str(exc).replace("force.controller.rate_hz", "planner.servo_rate_hz")
        raise JobError(message) from exc
    return controller, float(nominal)


def _supervisor_from_plan(
    controller: ControllerConfig, model: BaseModel | None, nominal: float, surface: SurfaceModel
) -> ControllerConfig:
    """The supervisor's defaults the plan knows: where contact is due, the stiffest region."""
    table_model = getattr(model, "controller", None) if model is not None else None
    sup_model = getattr(table_model, "supervisor", None) if table_model is not None else None
    given = sup_model.model_fields_set if sup_model is not None else set()
    known: dict[str, float] = {}
    if "expected_contact_m" not in given:
        # The plan puts the surface at the nominal piston position, the form error and the
        # tilt move it by a fraction of a millimetre: approach fast until just above it.
        known["expected_contact_m"] = nominal
    if "max_stiffness_N_per_m" not in given:
        # The job states the workpiece's stiffness: the approach speed is safe for its
        # stiffest region, not for the controller's generic range.
        regions = [r.stiffness_N_per_m for r in surface.stiffness_regions]
        stiffest = max([surface.stiffness_N_per_m, *regions])
        low = controller.supervisor.min_stiffness_N_per_m
        known["max_stiffness_N_per_m"] = max(float(stiffest), low)
    if not known:
        return controller
    try:
        return replace(controller, supervisor=replace(controller.supervisor, **known))
    except ValueError as exc:
        raise JobError(f"force.controller.supervisor: {exc}") from exc


def _surface(model: BaseModel | None, base: Path) -> SurfaceModel:
    if model is None:
        return SurfaceModel()
    given: dict[str, Any] = {}
    name = getattr(model, "real_mesh_file", None)
    if name is not None:
        path = check_input_file(base / name, "surface.real_mesh_file", JobError)
        check_mesh_file(path, "surface.real_mesh_file", JobError)
        try:
            given["real_mesh"] = MeshWorkpiece.load(path)
        except PlannerError as exc:
            raise JobError(f"surface.real_mesh_file: {exc}") from exc
    return _build(SurfaceModel, model, "surface", **given)


def _figuring(
    model: BaseModel,
    base: Path,
    path: PathParams,
    force_N: np.ndarray,
    tool: ToolParams,
    preston: PrestonParams,
    workpiece: Workpiece,
) -> FiguringSetup:
    """The `[figuring]` table, its map read and placed (bad files: exit 2 at loading)."""
    table_ = _build(FiguringTable, model, "figuring")
    pitch = getattr(path, "pitch_m", None)
    if pitch is None:
        kinds = [kind for kind, cls in PATH_KINDS.items() if "pitch_m" in cls.__dataclass_fields__]
        raise JobError(
            f"path.kind = {path.kind!r}: a figuring job needs a path of constant pitch, "
            f"path.kind one of {kinds}"
        )
    if force_N.size != 1 or not force_N[0] > 0:
        raise JobError(
            f"force.force_N = {force_N.tolist()}: a figuring job needs one constant force "
            "> 0 (the dwell map is solved for it) [N]"
        )
    try:
        return build_figuring_setup(
            table_,
            base,
            tool=tool,
            preston=preston,
            pitch_m=float(pitch),
            force_N=float(force_N[0]),
            workpiece_radius_m=workpiece.aperture_radius_m,
        )
    except FiguringError as exc:
        raise JobError(str(exc)) from exc


def parse_job(data: dict[str, Any], source: str, base: Path) -> Job:
    """Build a job from parsed TOML (paths relative to `base`).

    Raises:
        JobError: One line naming the key path, the value, what is allowed and the unit.
    """
    file = validate(JOB_MODEL, data, error=JobError)
    robot = _build(RobotTable, file.robot, "robot")
    geometry_path = (
        check_input_file(base / robot.geometry, "robot.geometry", JobError)
        if robot.geometry
        else None
    )
    try:
        geometry = load_geometry(geometry_path) if geometry_path else load_geometry()
    except ValueError as exc:
        raise JobError(f"robot.geometry: {exc}") from exc
    path_model = file.path
    path = (
        _build(PATH_KINDS[path_model.kind], path_model, "path")
        if path_model
        else next(iter(PATH_KINDS.values()))()
    )
    planner = _build(PlannerLimits, file.planner, "planner")
    force = _build(ForceTable, file.force, "force")
    # `polishplan run` simulates the nonlinear cylinder unless the job names another plant.
    try:
        plant, design_model = parse_plant(file.plant, "plant", JOB_PLANT_MODEL)
    except ValueError as exc:
        raise JobError(str(exc)) from exc
    controller, nominal = _controller(file.force, force, planner.servo_rate_hz, design_model)
    s, f = _force_profile(force)
    if np.any(f > controller.force_limit_N):
        raise JobError(
            f"force.force_N = {float(np.max(f))}: must be <= force.controller.force_limit_N = "
            f"{controller.force_limit_N} [N]"
        )
    surface = _surface(file.surface, base)
    controller = _supervisor_from_plan(controller, file.force, nominal, surface)
    job_table = _build(JobTable, file.job, "job")
    preview = _build(PreviewTable, file.preview, "preview")
    workpiece = _workpiece(file.workpiece, base)
    tool = _build(ToolParams, file.tool, "tool")
    preston = _build(PrestonParams, file.preston, "preston")
    figuring = (
        _figuring(file.figuring, base, path, f, tool, preston, workpiece)
        if file.figuring is not None
        else None
    )
    return Job(
        name=job_table.name or Path(source).stem,
        source=source,
        geometry=geometry,
        geometry_path=str(geometry_path) if geometry_path else None,
        workpiece=workpiece,
        path=path,
        planner=planner,
        controller=controller,
        plant=plant,
        force_s_m=s,
        force_N=f,
        nominal_piston_m=nominal,
        surface=surface,
        tool=tool,
        export=_build(ExportSettings, file.export, "export"),
        preston=preston,
        preview_form_exaggeration=preview.form_error_exaggeration,
        figuring=figuring,
        output=_build(OutputTable, file.output, "output"),
    )


def load_job(path: str | Path | None = None) -> Job:
    """Read and validate a job file (default: the built-in aluminium-plate job).

    Raises:
        JobError: The message starts with the file and names the key path, the value and
            the allowed range with its unit.
    """
    path = DEFAULT_JOB_PATH if path is None else Path(path)
    data = read_toml(path, "job", JobError)
    if not data:  # a file truncated to nothing ran the built-in defaults as if it were a job
        raise JobError(
            f"{path}: empty (no table, no key): a job file holds at least one table "
            "(docs/schema.md); `polishplan run` without a file runs the default job"
        )
    try:
        return parse_job(data, str(path), path.parent)
    except JobError as exc:
        raise JobError(f"{path}: {exc}") from exc


def load_job_data(path: str | Path) -> dict[str, Any]:
    """A job file's raw data (for `parse_job_with_overrides`).

    Raises:
        JobError: The file is missing, not a regular file, or not TOML.
    """
    return read_toml(Path(path), "job", JobError)


def describe_job_key(dotted: str) -> FieldInfo:
    """What a dotted job key allows (type, unit, range, default, meaning), for sweeps.

    Raises:
        JobError: No such key (names the part that is not one and what is allowed there).
    """
    try:
        return key_info(JOB_MODEL, dotted)
    except ValueError as exc:
        raise JobError(str(exc)) from exc


def parse_job_with_overrides(
    raw: dict[str, Any],
    overrides: dict[str, Any],
    *,
    source: str = "<in memory>",
    base: str | Path = ".",
) -> Job:
    """A job from a file's raw data with `{"table.key": value}` overrides applied.

    For sweeps: `parse_job_with_overrides(raw, {"surface.stiffness_N_per_m": 3e4})` is the job
    with that stiffness, validated as the file would be; `raw` is not changed.

    Raises:
        JobError: A key path is malformed, or the result is not a valid job (names the key).
    """
    try:
        data = apply_overrides(raw, overrides)
    except ValueError as exc:
        raise JobError(str(exc)) from exc
    return parse_job(data, source, Path(base))
