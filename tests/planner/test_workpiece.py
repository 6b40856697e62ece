"""Workpieces: analytic projections, mesh ray casting with smooth normals, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from planner import FlatPlate, MeshWorkpiece, Placement, SphericalMirror, WorkpieceError

UV = np.column_stack([np.linspace(-0.15, 0.15, 301), 0.05 * np.sin(np.linspace(0, 6, 301))])


@pytest.mark.parametrize("concave", [True, False])
def test_sphere_points_lie_on_the_sphere_with_radial_normals(concave: bool) -> None:
    mirror = SphericalMirror(radius_of_curvature_m=1.0, aperture_m=0.4, concave=concave)
    points, normals = mirror.project(UV)
    centre = np.array([0.0, 0.0, 1.0 if concave else -1.0])
    np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), 1.0, atol=1e-12)
    radial = (centre - points) if concave else (points - centre)
    np.testing.assert_allclose(normals, radial, atol=1e-12)
    assert np.all(normals[:, 2] > 0)  # outward: towards the tool


def test_placement_moves_points_and_turns_normals() -> None:
    plate = FlatPlate(
        placement=Placement(translation_m=(0.0, 0.0, 0.0005), rpy_rad=(0.01, 0.0, 0.0))
    )
    points, normals = plate.project(np.array([[0.0, 0.1]]))
    np.testing.assert_allclose(points[0], [0.0, 0.1 * np.cos(0.01), 0.0005 + 0.1 * np.sin(0.01)])
    np.testing.assert_allclose(normals[0], [0.0, -np.sin(0.01), np.cos(0.01)], atol=1e-15)


def _faceted_mirror(tmp_path: Path) -> MeshWorkpiece:
    mesh = SphericalMirror(radius_of_curvature_m=1.0, aperture_m=0.4).build_mesh()
    path = tmp_path / "mirror.stl"
    mesh.export(path)
    return MeshWorkpiece.load(path)


def test_mesh_normals_are_smooth_and_close_to_the_true_normals(tmp_path: Path) -> None:
    faceted = _faceted_mirror(tmp_path)
    exact = SphericalMirror(radius_of_curvature_m=1.0, aperture_m=0.4)
    points, normals = faceted.project(UV)
    true_points, true_normals = exact.project(UV)
    facet_normals = faceted.mesh.face_normals
    facet_angles = np.degrees(np.arccos(np.clip(facet_normals[:, 2], -1, 1)))
    angle = np.degrees(np.arccos(np.clip(np.sum(normals * true_normals, axis=1), -1, 1)))
    # Interpolated normals: far closer to the truth than the facets' steps, and no jumps.
    assert np.max(angle) < 0.05

    def steps(n: np.ndarray) -> np.ndarray:
        return np.degrees(np.arccos(np.clip(np.sum(n[1:] * n[:-1], axis=1), -1, 1)))

    # The axis turns between samples as the true normal does (no facet-to-facet jumps).
    assert np.max(np.abs(steps(normals) - steps(true_normals))) < 0.01
    assert np.max(np.abs(points[:, 2] - true_points[:, 2])) < 5e-5  # chord sag of the facets
    assert np.ptp(facet_angles) > 5.0  # the mesh really is faceted


def test_points_outside_the_workpiece_are_named() -> None:
    with pytest.raises(
        WorkpieceError,
        match=r"path point 1 .* radius 0\.2500 m, leaves the plate \(usable radius 0\.2000 m\)",
    ):
        FlatPlate().project(np.array([[0.0, 0.0], [0.25, 0.0]]))


def test_bad_workpieces(tmp_path: Path) -> None:
    with pytest.raises(WorkpieceError, match="no such file"):
        MeshWorkpiece.load(tmp_path / "none.stl")
    (tmp_path / "junk.stl").write_text("not a mesh")
    with pytest.raises(WorkpieceError, match=r"junk\.stl"):
        MeshWorkpiece.load(tmp_path / "junk.stl")
    with pytest.raises(
        WorkpieceError, match=r"SphericalMirror\.aperture_m = 3\.0: must be < 2 radius_of"
    ):
        SphericalMirror(radius_of_curvature_m=1.0, aperture_m=3.0)
    with pytest.raises(WorkpieceError, match=r"FlatPlate\.diameter_m = 0: must be a number in \(0"):
        FlatPlate(diameter_m=0)
    assert isinstance(FlatPlate().build_mesh(), trimesh.Trimesh)


def _flat_grid(half_width_m: float, n: int = 11) -> trimesh.Trimesh:
    """A flat square surface at z = 0, n x n vertices."""
    g = np.linspace(-half_width_m, half_width_m, n)
    x, y = np.meshgrid(g, g, indexing="ij")
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    k = np.arange(x.size).reshape(n, n)
    a, b, c, d = k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[1:, 1:].ravel(), k[:-1, 1:].ravel()
    faces = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return trimesh.Trimesh(vertices, faces, process=False)


def test_a_mesh_in_millimetres_is_refused_with_the_hint(tmp_path: Path) -> None:
    _flat_grid(0.2).export(tmp_path / "metres.stl")
    assert MeshWorkpiece.load(tmp_path / "metres.stl").aperture_radius_m == pytest.approx(
        0.2 * np.sqrt(2)
    )
    _flat_grid(200.0).export(tmp_path / "mm.stl")  # the same plate exported in millimetres
    with pytest.raises(WorkpieceError, match=r"spans 400 x 400 x 0 m: .* at most 10 m .*milli"):
        MeshWorkpiece.load(tmp_path / "mm.stl")


def test_a_truncated_binary_stl_names_its_sizes(tmp_path: Path) -> None:
    # trimesh read it as ASCII and failed on "No module named 'charset_normalizer'".
    data = _flat_grid(0.2).export(file_type="stl")
    (tmp_path / "cut.stl").write_bytes(data[: 84 + 50 * 30])
    with pytest.raises(
        WorkpieceError, match=r"header says 200 triangles \(10,084 bytes\) but the "
    ):
        MeshWorkpiece.load(tmp_path / "cut.stl")


def test_an_unknown_mesh_format_is_named(tmp_path: Path) -> None:
    (tmp_path / "w.xyz").write_text("0 0 0\n1 0 0\n")
    with pytest.raises(WorkpieceError, match=r"unknown mesh format '\.xyz' \(one of \.stl, "):
        MeshWorkpiece.load(tmp_path / "w.xyz")


def test_a_non_finite_vertex_is_refused() -> None:
    from planner.workpiece import _check_vertices

    mesh = _flat_grid(0.2)
    mesh.vertices[3] = [np.nan, 0.0, 0.0]
    with pytest.raises(WorkpieceError, match=r"vertex 3 is \[nan, 0.0, 0.0\]: every coordinate"):
        _check_vertices(mesh, "'w.ply'")
