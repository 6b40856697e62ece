"""A job's `[figuring]` table turned into what the run needs: the placed map, the TIF, the pitch.

Read when the job is loaded, so a bad map (missing, unknown format, smaller than the clear
aperture, no pixel size, all pixels invalid) is exit 2 before anything runs or is written.
The figuring grid is the removal map's spacing (`[preston] grid_step_m`) over the clear
aperture widened by the TIF's radius and two nodes (the dwell region needs one node free).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from process.figuring.exceptions import FiguringError
from process.figuring.readers import READERS, read_measured_surface
from process.figuring.surface_map import PlacedSurface, SurfacePlacement, place_surface
from process.figuring.tif import ToolInfluence, compute_preston_tif, read_tif_csv
from process.job_tables import FiguringTable, PrestonParams, ToolParams
from process.removal import PlanetaryHead
from robot_description.schema.files import check_input_file

__all__ = ["FiguringSetup", "build_figuring_setup"]


@dataclass(frozen=True, kw_only=True, eq=False)
class FiguringSetup:
    """What a figuring job corrects and with what.

    Attributes:
        table: The job's `[figuring]` table.
        surface: The measured error placed on the figuring grid, terms removed.
        tif: The removal rate per newton on the same spacing.
        pitch_m: The path's pitch (raster lines or spiral turns apart) [m].
        force_N: The constant contact force the dwell is solved for [N].
    """

    table: FiguringTable
    surface: PlacedSurface
    tif: ToolInfluence
    pitch_m: float
    force_N: float


def build_figuring_setup(
    table: FiguringTable,
    base: Path,
    *,
    tool: ToolParams,
    preston: PrestonParams,
    pitch_m: float,
    force_N: float,
    workpiece_radius_m: float,
) -> FiguringSetup:
    """Read the map (relative to `base`) and the TIF, and place the map.

    Raises:
        FiguringError: The map or TIF file is bad, or the clear aperture does not fit (the
            message names the file, the key and the value).
    """
    radius = table.clear_aperture_radius_m
    if radius > workpiece_radius_m + 1e-12:
        raise FiguringError(
            f"figuring.clear_aperture_radius_m = {radius!r}: must be <= the workpiece's usable "
            f"radius {workpiece_radius_m:.6g} [m]"
        )
    step = preston.grid_step_m
    if table.tif_file:
        path = check_input_file(base / table.tif_file, "figuring.tif_file", FiguringError)
        tif = read_tif_csv(path, step)
    else:
        head = PlanetaryHead.from_rpm(
            tool.pad_radius_m, tool.revolution_rpm, tool.rotation_rpm, tool.eccentricity_m
        )
        tif = compute_preston_tif(head, preston.coefficient_m2_per_N, step)
    map_file = base / table.measured_surface_file
    if map_file.suffix.lower() in READERS:  # an unknown format is named first
        check_input_file(map_file, "figuring.measured_surface_file", FiguringError)
    raw = read_measured_surface(map_file)
    if table.apply_wedge:
        raw = raw.as_surface()
    placement = SurfacePlacement(
        clear_aperture_radius_m=radius,
        pixel_size_m=table.pixel_size_m,
        rotation_rad=table.rotation_rad,
        flip_v=table.flip_v,
        remove_terms=table.remove_terms,
    )
    surface = place_surface(
        raw, placement, half_width_m=radius + tif.radius_m + 2 * step, step_m=step
    )
    return FiguringSetup(
        table=table, surface=surface, tif=tif, pitch_m=float(pitch_m), force_N=float(force_N)
    )
