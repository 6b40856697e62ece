"""Workpieces: a flat plate, a spherical mirror, any mesh; placed in the robot's world frame.

Each workpiece has a local frame whose z axis is its outward normal at the centre and whose
(u, v) = (x, y) plane carries the planned path. `project` puts path points on the surface
along the approach direction (local -z): analytically for the plate and the sphere, by ray
casting for a mesh, whose normals are interpolated across facets (barycentric blend of the
vertex normals) so that the tool axis does not jump from facet to facet.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, NamedTuple

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from planner.exceptions import WorkpieceError
from robot_description.schema import check_fields, param

__all__ = [
    "FlatPlate",
    "MeshWorkpiece",
    "Placement",
    "SphericalMirror",
    "SurfacePoints",
    "Workpiece",
]

FloatArray = NDArray[np.float64]


class SurfacePoints(NamedTuple):
    """Points on the surface (N x 3) [m] and unit outward normals (N x 3), world frame."""

    points_m: FloatArray
    normals: FloatArray


@dataclass(frozen=True, kw_only=True)
class Placement:
    """Pose of a workpiece's local frame in the world frame.

    Attributes:
        translation_m: Origin of the local frame [m].
        rpy_rad: Roll, pitch, yaw (fixed x, y, z axes) of the local frame [rad].
    """

    translation_m: tuple[float, float, float] = param((0.0, 0.0, 0.0), "m")
    rpy_rad: tuple[float, float, float] = param((0.0, 0.0, 0.0), "rad")

    def __post_init__(self) -> None:
        check_fields(self, WorkpieceError)

    @property
    def matrix(self) -> FloatArray:
        """4 x 4 transform world <- local."""
        r, p, y = self.rpy_rad
        rotation = trimesh.transformations.euler_matrix(r, p, y, "sxyz")
        rotation[:3, 3] = self.translation_m
        return rotation

    def to_world(self, points: FloatArray, normals: FloatArray) -> SurfacePoints:
        """Points and normals from the local frame to the world frame."""
        m = self.matrix
        if np.array_equal(m, np.eye(4)):
            return SurfacePoints(points, normals)
        # Column by column: (N x 3) @ (3 x 3) through BLAS is slow for tall thin arrays here.
        rotation = m[:3, :3]
        world_points = _rotate(points, rotation) + m[:3, 3]
        return SurfacePoints(world_points, _rotate(normals, rotation))


def _rotate(vectors: FloatArray, rotation: FloatArray) -> FloatArray:
    x, y, z = vectors[:, 0:1], vectors[:, 1:2], vectors[:, 2:3]
    return x * rotation[:, 0] + y * rotation[:, 1] + z * rotation[:, 2]


@dataclass(frozen=True, kw_only=True)
class Workpiece:
    """Base of the workpieces: a name, a placement, the radius the path must stay inside."""

    name: str = "workpiece"
    placement: Placement = field(default_factory=Placement)

    @property
    def aperture_radius_m(self) -> float:
        """Radius of the usable surface about the local origin [m]."""
        raise NotImplementedError

    def project_local(self, uv: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Surface points and outward normals in the local frame for (u, v) points."""
        raise NotImplementedError

    def project(self, uv: ArrayLike) -> SurfacePoints:
        """Surface points and outward normals (world) under the (u, v) points [m].

        Raises:
            WorkpieceError: A point lies outside the usable surface (names it and the radius).
        """
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        radius = np.hypot(uv[:, 0], uv[:, 1])
        outside = radius > self.aperture_radius_m + 1e-12
        if np.any(outside):
            i = int(np.argmax(outside))
            raise WorkpieceError(
                f"path point {i} at (u, v) = ({uv[i, 0]:.4f}, {uv[i, 1]:.4f}) m, radius "
                f"{radius[i]:.4f} m, leaves the {self.name} (usable radius "
                f"{self.aperture_radius_m:.4f} m)"
            )
        return self.placement.to_world(*self.project_local(uv))

    def intersect(self, points_m: ArrayLike, directions: ArrayLike) -> FloatArray:
        """Signed distance along each unit direction from each point to the surface [m].

        NaN where the line misses the surface. Analytic for the plate and the sphere, by
        ray casting (both ways) for a mesh.
        """
        m = self.placement.matrix
        rotation, origin = m[:3, :3], m[:3, 3]
        p = (np.atleast_2d(points_m) - origin) @ rotation
        d = np.atleast_2d(directions) @ rotation
        return self._intersect_local(p, d)

    def _intersect_local(self, p: FloatArray, d: FloatArray) -> FloatArray:
        mesh = self._local_mesh()
        out = np.full(p.shape[0], np.nan)
        for sign in (1.0, -1.0):
            locations, index_ray, _ = mesh.ray.intersects_location(p, sign * d, multiple_hits=False)
            if len(index_ray):
                distance = sign * np.einsum(
                    "ij,ij->i", locations - p[index_ray], sign * d[index_ray]
                )
                take = np.isnan(out[index_ray]) | (np.abs(distance) < np.abs(out[index_ray]))
                out[index_ray[take]] = distance[take]
        return out

    def build_mesh(self) -> trimesh.Trimesh:
        """A triangle mesh of the workpiece in the world frame (for previews)."""
        mesh = self._local_mesh()
        mesh.apply_transform(self.placement.matrix)
        return mesh

    def _local_mesh(self) -> trimesh.Trimesh:
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class FlatPlate(Workpiece):
    """A circular plate, top surface at local z = 0 (the paper's aluminium plate).

    Attributes:
        diameter_m: Plate diameter (paper: 400 mm) [m].
        thickness_m: Plate thickness, for drawing [m].
    """

    kind: ClassVar[str] = "plate"

    name: str = param("plate", in_file=False)
    diameter_m: float = param(0.4, "m", gt=0.0, le=10.0)
    thickness_m: float = param(0.02, "m", gt=0.0, le=1.0)

    def __post_init__(self) -> None:
        check_fields(self, WorkpieceError)

    @property
    def aperture_radius_m(self) -> float:
        """Radius of the usable surface about the local origin [m]."""
        return 0.5 * self.diameter_m

    def project_local(self, uv: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Surface points and outward normals in the local frame for (u, v) points."""
        points = np.zeros((uv.shape[0], 3))
        points[:, :2] = uv
        normals = np.zeros((uv.shape[0], 3))
        normals[:, 2] = 1.0
        return points, normals

    def _intersect_local(self, p: FloatArray, d: FloatArray) -> FloatArray:
        with np.errstate(divide="ignore", invalid="ignore"):
            distance = -p[:, 2] / d[:, 2]
        return np.where(np.abs(d[:, 2]) > 1e-12, distance, np.nan)

    def _local_mesh(self) -> trimesh.Trimesh:
        mesh = trimesh.creation.cylinder(
            radius=0.5 * self.diameter_m, height=self.thickness_m, sections=96
        )
        mesh.apply_translation([0.0, 0.0, -0.5 * self.thickness_m])
        return mesh


@dataclass(frozen=True, kw_only=True)
class SphericalMirror(Workpiece):
    """A spherical mirror with its vertex at the local origin.

    Attributes:
        radius_of_curvature_m: R [m].
        aperture_m: Diameter of the mirror [m].
        concave: True: centre of curvature on the +z side (a concave mirror facing up).
        thickness_m: Edge thickness, for drawing [m].
    """

    kind: ClassVar[str] = "mirror"

    name: str = param("mirror", in_file=False)
    radius_of_curvature_m: float = param(1.0, "m", gt=0.0, le=1e3)
    aperture_m: float = param(0.4, "m", gt=0.0, le=2e3)
    concave: bool = param(True)
    thickness_m: float = param(0.04, "m", gt=0.0, le=1.0)

    def __post_init__(self) -> None:
        check_fields(self, WorkpieceError)
        if self.aperture_m >= 2.0 * self.radius_of_curvature_m:
            raise WorkpieceError(
                f"SphericalMirror.aperture_m = {self.aperture_m}: must be < 2 "
                f"radius_of_curvature_m = {2 * self.radius_of_curvature_m} m"
            )

    @property
    def aperture_radius_m(self) -> float:
        """Radius of the usable surface about the local origin [m]."""
        return 0.5 * self.aperture_m

    def project_local(self, uv: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Surface points and outward normals in the local frame for (u, v) points."""
        r2 = np.sum(uv**2, axis=1)
        big_r = self.radius_of_curvature_m
        sign = 1.0 if self.concave else -1.0
        z = sign * (big_r - np.sqrt(big_r**2 - r2))
        points = np.column_stack([uv, z])
        centre = np.array([0.0, 0.0, sign * big_r])
        normals = sign * (centre - points) / big_r
        return points, normals / np.linalg.norm(normals, axis=1, keepdims=True)

    def _intersect_local(self, p: FloatArray, d: FloatArray) -> FloatArray:
        # |p + t d - c| = R, the root on the mirror's side (nearer the vertex).
        big_r = self.radius_of_curvature_m
        centre = np.array([0.0, 0.0, big_r if self.concave else -big_r])
        w = p - centre
        b = np.einsum("ij,ij->i", w, d)
        c = np.einsum("ij,ij->i", w, w) - big_r**2
        disc = b * b - c
        root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        candidates = np.stack([-b - root, -b + root], axis=1)
        hit = p[:, None, :] + candidates[:, :, None] * d[:, None, :]
        near_vertex = np.abs(hit[:, :, 2]) < 0.5 * big_r
        best = np.where(near_vertex, np.abs(candidates), np.inf)
        k = np.argmin(best, axis=1)
        out = candidates[np.arange(p.shape[0]), k]
        return np.where(np.isfinite(np.min(best, axis=1)), out, np.nan)

    def _local_mesh(self) -> trimesh.Trimesh:
        rings, sectors = 40, 96
        radii = np.linspace(0.0, self.aperture_radius_m, rings + 1)
        angles = np.linspace(0.0, 2 * np.pi, sectors, endpoint=False)
        rr, aa = np.meshgrid(radii[1:], angles, indexing="ij")
        uv = np.column_stack([(rr * np.cos(aa)).ravel(), (rr * np.sin(aa)).ravel()])
        top, _ = self.project_local(np.vstack([[0.0, 0.0], uv]))
        faces = []
        for j in range(sectors):  # centre fan
            faces.append([0, 1 + j, 1 + (j + 1) % sectors])
        for i in range(rings - 1):
            for j in range(sectors):
                a = 1 + i * sectors + j
                b = 1 + i * sectors + (j + 1) % sectors
                faces += [[a, a + sectors, b], [b, a + sectors, b + sectors]]
        return trimesh.Trimesh(top, np.array(faces), process=False)


MESH_FORMATS = ("stl", "obj", "ply", "off", "glb", "gltf")
"""Mesh file extensions read (by trimesh)."""
MAX_MESH_SPAN_M = 10.0
"""Largest extent of a mesh workpiece along any axis [m]: the plate's largest diameter. A
400 mm part exported in millimetres spans 400 "m" and is refused with the hint."""


def _check_binary_stl(path: Path) -> None:
    """A binary STL's size must be its header's: 84 B + 50 B a triangle.

    trimesh reads a binary STL whose size disagrees as ASCII, which fails on a missing text
    decoder ("No module named 'charset_normalizer'"), not on the file.
    """
    with path.open("rb") as stream:
        head = stream.read(84)
    size = path.stat().st_size
    if len(head) < 84:
        return  # shorter than a binary header: ASCII or empty, trimesh says which
    count = int.from_bytes(head[80:84], "little")
    if 84 + 50 * count == size or head.lstrip().lower().startswith(b"solid"):
        return  # binary of the right size, or ASCII
    raise WorkpieceError(
        f"mesh file {str(path)!r}: a binary STL whose header says {count:,} triangles "
        f"({84 + 50 * count:,} bytes) but the file has {size:,} bytes: truncated or not an STL"
    )


def _check_vertices(mesh: trimesh.Trimesh, shown: str) -> None:
    """Finite vertices, and an extent a workpiece can have in metres."""
    vertices = np.asarray(mesh.vertices)
    bad = np.flatnonzero(~np.all(np.isfinite(vertices), axis=1))
    if bad.size:
        raise WorkpieceError(
            f"mesh file {shown}: vertex {int(bad[0])} is {vertices[bad[0]].tolist()}: "
            f"every coordinate must be finite ({bad.size} vertices are not) [m]"
        )
    span = np.ptp(vertices, axis=0)
    if float(np.max(span)) > MAX_MESH_SPAN_M:
        raise WorkpieceError(
            f"mesh file {shown}: spans {span[0]:.4g} x {span[1]:.4g} x {span[2]:.4g} m: a "
            f"workpiece is at most {MAX_MESH_SPAN_M:g} m across; mesh files are read in "
            "metres (a file in millimetres? scale it by 0.001)"
        )


@dataclass(frozen=True, kw_only=True)
class MeshWorkpiece(Workpiece):
    """Any surface trimesh loads (STL, OBJ, PLY), in its own local frame (z: outward).

    Attributes:
        mesh: The triangle mesh, local frame [m].
        source: Where it was loaded from.
    """

    name: str = "mesh"
    mesh: trimesh.Trimesh = field(default_factory=lambda: trimesh.creation.box((0.4, 0.4, 0.02)))
    source: str = "<in memory>"

    @classmethod
    def load(cls, path: str | Path, placement: Placement | None = None) -> MeshWorkpiece:
        """Load a mesh file.

        Raises:
            WorkpieceError: The file is missing, unreadable, or holds no triangles.
        """
        path = Path(path)
        shown = repr(str(path))
        if not path.is_file():
            raise WorkpieceError(f"mesh file {shown}: no such file")
        suffix = path.suffix.lower().lstrip(".")
        if suffix not in MESH_FORMATS:
            raise WorkpieceError(
                f"mesh file {shown}: unknown mesh format {path.suffix!r} (one of "
                f"{', '.join('.' + f for f in MESH_FORMATS)})"
            )
        if suffix == "stl":
            _check_binary_stl(path)
        try:
            mesh = trimesh.load(path, force="mesh")
        except Exception as exc:  # trimesh raises many kinds for a bad file
            raise WorkpieceError(f"mesh file {shown}: cannot load it ({exc})") from exc
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise WorkpieceError(f"mesh file {shown}: holds no triangles")
        _check_vertices(mesh, shown)
        return cls(name=path.stem, mesh=mesh, source=str(path), placement=placement or Placement())

    @property
    def aperture_radius_m(self) -> float:
        """Radius of the usable surface about the local origin [m]."""
        vertices = self.mesh.vertices
        return float(np.max(np.hypot(vertices[:, 0], vertices[:, 1])))

    def project_local(self, uv: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Surface points and outward normals in the local frame for (u, v) points."""
        mesh = self.mesh
        top = float(mesh.bounds[1, 2]) + 1.0
        origins = np.column_stack([uv, np.full(uv.shape[0], top)])
        directions = np.tile([0.0, 0.0, -1.0], (uv.shape[0], 1))
        locations, index_ray, index_tri = mesh.ray.intersects_location(
            origins, directions, multiple_hits=False
        )
        if len(index_ray) < uv.shape[0]:
            missed = np.setdiff1d(np.arange(uv.shape[0]), index_ray)[0]
            raise WorkpieceError(
                f"path point {missed} at (u, v) = ({uv[missed, 0]:.4f}, {uv[missed, 1]:.4f}) m "
                f"misses the mesh {self.source}"
            )
        order = np.argsort(index_ray)
        locations, index_tri = locations[order], index_tri[order]
        triangles = mesh.triangles[index_tri]
        barycentric = trimesh.triangles.points_to_barycentric(triangles, locations)
        vertex_normals = mesh.vertex_normals[mesh.faces[index_tri]]
        normals = np.einsum("nk,nkj->nj", barycentric, vertex_normals)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        normals *= np.sign(normals[:, 2:3])  # outward = towards the tool, local +z
        return locations, normals

    def _local_mesh(self) -> trimesh.Trimesh:
        return self.mesh.copy()
