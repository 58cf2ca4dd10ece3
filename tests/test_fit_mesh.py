"""Meshes as fit data (vfix.geometry.fitting.mesh, extra ``vfix[mesh]``): files written here
with trimesh, region selection, fits of mesh regions, the forbidden region of a mesh."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from vfix.errors import InvalidGeometry, MissingDependency
from vfix.geometry import Cylinder, Plane, Sphere, fit_surface
from vfix.geometry.fitting import face_groups, load_mesh, region_faces, sample_faces

trimesh = pytest.importorskip("trimesh", reason="extra vfix[mesh] (in the test extra)")


@pytest.fixture(scope="module")
def part(tmp_path_factory):
    """A 0.2 x 0.1 x 0.05 m block at (0.85, 0, 0.8) and a cylinder (R 40 mm, 96 segments),
    written as STL, OBJ and PLY."""
    d = tmp_path_factory.mktemp("meshes")
    box = trimesh.creation.box(extents=[0.2, 0.1, 0.05])
    box.apply_translation([0.85, 0.0, 0.8])
    cyl = trimesh.creation.cylinder(radius=0.04, height=0.12, sections=96)
    cyl.apply_translation([0.9, 0.0, 0.75])
    files = {}
    for name, m in (("box", box), ("cylinder", cyl)):
        for ext in ("stl", "obj", "ply"):
            p = d / f"{name}.{ext}"
            m.export(p)
            files[name, ext] = p
    return files


@pytest.mark.parametrize("ext", ["stl", "obj", "ply"])
def test_loaded_mesh_has_the_written_geometry(part, ext):
    m = load_mesh(part["box", ext])
    assert np.allclose(m.bounds, [[0.75, -0.05, 0.775], [0.95, 0.05, 0.825]])
    assert m.area == pytest.approx(2 * (0.2 * 0.1 + 0.2 * 0.05 + 0.1 * 0.05))
    assert len(face_groups(m)) == 6  # a block: six flat faces split at 90° edges


def test_region_selection_by_box_seed_radius_and_face_group(part):
    m = load_mesh(part["box", "stl"])
    top = region_faces(m, box=[[0.7, -0.1, 0.82], [1.0, 0.1, 0.83]])
    assert np.allclose(np.asarray(m.face_normals)[top], [0, 0, 1])
    ball = region_faces(m, seed=[0.95, 0.0, 0.8], radius=0.03)
    assert np.allclose(np.asarray(m.face_normals)[ball], [1, 0, 0])  # the +x end face
    g = face_groups(m)[0]  # the largest groups are the two 0.2 x 0.1 faces
    both = region_faces(m, faces=g, box=[[0.7, -0.1, 0.7], [1.0, 0.1, 0.9]])
    assert set(both) == set(g)
    with pytest.raises(InvalidGeometry, match="selects no faces"):
        region_faces(m, seed=[0.0, 0.0, 0.0], radius=0.01)
    with pytest.raises(InvalidGeometry, match="seed and radius go together"):
        region_faces(m, seed=[0.0, 0.0, 0.0])


def test_fits_of_mesh_regions_recover_the_plane_and_the_cylinder(part):
    from vfix.geometry import fit_cylinder, fit_plane

    m = load_mesh(part["box", "ply"])
    top = region_faces(m, box=[[0.7, -0.1, 0.82], [1.0, 0.1, 0.83]])
    pts, nrm = sample_faces(m, top, 2000, seed=1)
    assert np.allclose(nrm, [0, 0, 1])
    plane = fit_plane(pts)
    assert isinstance(plane, Plane) and plane.fit_report.max < 1e-9
    assert np.allclose(plane.normal_at([0, 0]), [0, 0, 1])
    assert plane.point_at([0, 0])[2] == pytest.approx(0.825)
    c = load_mesh(part["cylinder", "stl"])
    side = face_groups(c)[0]
    cyl = fit_cylinder(sample_faces(c, side, 4000, seed=2)[0])
    assert isinstance(cyl, Cylinder)
    # the 96-gon's faceting: the flats lie between R cos(π/96) and R
    assert 0.04 * np.cos(np.pi / 96) < cyl.radius < 0.04
    assert abs(abs(cyl.axis @ [0, 0, 1]) - 1) < 1e-6
    assert cyl.height == pytest.approx(0.12, abs=1e-3)


def test_bspline_fit_of_a_curved_mesh_region(tmp_path):
    x, y = np.meshgrid(np.linspace(-0.1, 0.1, 41), np.linspace(-0.1, 0.1, 41), indexing="ij")
    z = 0.8 + (x**2 - y**2) / 0.6
    V = np.column_stack([0.85 + x.ravel(), y.ravel(), z.ravel()])
    F = []
    for i in range(40):
        for j in range(40):
            a = i * 41 + j
            F += [[a, a + 41, a + 1], [a + 1, a + 41, a + 42]]
    trimesh.Trimesh(V, np.array(F)).export(tmp_path / "saddle.stl")
    m = load_mesh(tmp_path / "saddle.stl")
    pts, _ = sample_faces(m, np.arange(len(m.faces)), 8000, seed=3)
    s = fit_surface(pts)
    # the triangles deviate from the saddle by ≤ h²κ/8 = (5 mm)²·(1/0.3 m)/8 ≈ 10 µm
    g = np.random.default_rng(0).uniform(0.05, 0.95, (300, 2))
    P = s.points(g)
    truth = 0.8 + ((P[:, 0] - 0.85) ** 2 - P[:, 1] ** 2) / 0.6
    assert np.max(np.abs(P[:, 2] - truth)) < 2e-5


def test_forbidden_region_inside_a_block_is_its_distance_to_the_faces(part):
    from vfix.fixtures import region_from_mesh

    region = region_from_mesh(load_mesh(part["box", "stl"]))
    assert len(region.patches) == 6 and all(isinstance(p.surface, Plane) for p in region.patches)
    assert len(region.edges) == 12 and len(region.vertices) == 8  # found by the region
    assert region.signed_distance([0.85, 0.0, 0.8]) == pytest.approx(0.025, abs=1e-7)
    assert region.signed_distance([0.93, 0.01, 0.81]) == pytest.approx(0.015, abs=1e-7)
    assert region.signed_distance([0.85, 0.0, 0.84]) == pytest.approx(-0.015, abs=1e-7)
    rng = np.random.default_rng(0)
    for p in rng.uniform([0.7, -0.1, 0.75], [1.0, 0.1, 0.85], (200, 3)):
        d = np.abs(p - [0.85, 0.0, 0.8]) - [0.1, 0.05, 0.025]
        inside = bool(np.all(d < 0))
        assert (region.signed_distance(p) > 0) == inside
        if inside:
            assert region.signed_distance(p) == pytest.approx(-d.max(), abs=1e-7)


def test_forbidden_region_inside_a_cylinder_mesh_uses_a_cylinder_and_two_caps(part):
    from vfix.fixtures import region_from_mesh

    region = region_from_mesh(load_mesh(part["cylinder", "obj"]), tolerance=5e-4)
    kinds = sorted(type(p.surface).__name__ for p in region.patches)
    assert kinds == ["Cylinder", "Plane", "Plane"]
    assert region.signed_distance([0.9, 0.0, 0.75]) == pytest.approx(0.04, abs=2e-4)
    assert region.signed_distance([0.93, 0.0, 0.75]) == pytest.approx(0.01, abs=2e-4)
    assert region.signed_distance([0.9, 0.0, 0.80]) == pytest.approx(0.01, abs=1e-6)
    assert region.signed_distance([0.96, 0.0, 0.75]) < 0


def test_forbidden_region_off_a_single_smooth_piece_and_refusals():
    from vfix.fixtures import region_from_mesh

    dome = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    dome.apply_translation([0.9, 0.0, 0.7])
    region = region_from_mesh(dome, side="outside", tolerance=5e-4)
    (patch,) = region.patches
    assert isinstance(patch.surface, Sphere)
    assert patch.surface.radius == pytest.approx(0.1, abs=1e-3)
    assert region.signed_distance([0.9, 0.0, 0.83]) == pytest.approx(0.03, abs=1e-3)
    with pytest.raises(InvalidGeometry, match="union of their outer sides"):
        region_from_mesh(trimesh.creation.box(extents=[0.1, 0.1, 0.1]), side="outside")
    a = trimesh.creation.box(extents=[0.2, 0.1, 0.05])
    b = trimesh.creation.box(extents=[0.05, 0.1, 0.1])
    b.apply_translation([0.075, 0.0, 0.05])
    with pytest.raises(InvalidGeometry, match="needs a convex mesh"):
        region_from_mesh(trimesh.util.concatenate([a, b]))


def test_missing_trimesh_names_the_extra(monkeypatch, part):
    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(MissingDependency, match=r"pip install 'vfix\[mesh\]'"):
        load_mesh(part["box", "stl"])


def test_bad_mesh_files_raise_invalid_geometry(tmp_path):
    with pytest.raises(InvalidGeometry, match="not found"):
        load_mesh(tmp_path / "nope.stl")
    (tmp_path / "empty.stl").write_text("solid empty\nendsolid empty\n")
    with pytest.raises(InvalidGeometry, match=r"empty\.stl"):
        load_mesh(tmp_path / "empty.stl")


def test_scenario_fit_of_a_mesh_region_and_its_bad_keys(part):
    from vfix.errors import ScenarioError
    from vfix.scenarios.factories import build_manifold
    from vfix.scenarios.reader import Table

    base = {"type": "fit", "data": str(part["cylinder", "stl"]), "samples": 3000}
    cyl = build_manifold(Table({**base, "fit": "cylinder", "region": {"group": 0}}, "f.toml", "m"))
    assert isinstance(cyl, Cylinder) and 0.04 * np.cos(np.pi / 96) < cyl.radius < 0.04
    top = {"box": [[0.8, -0.1, 0.8], [1.0, 0.1, 0.82]]}
    plane = build_manifold(Table({**base, "fit": "plane", "region": top}, "f.toml", "m"))
    assert np.allclose(plane.normal_at([0, 0]), [0, 0, 1]) and plane.fit_report.max < 1e-9
    with pytest.raises(ScenarioError, match=r"\[m\.region\.bx\] unknown key; did you mean 'box'"):
        build_manifold(Table({**base, "fit": "plane", "region": {"bx": 1}}, "f.toml", "m"))
    with pytest.raises(ScenarioError, match=r"\[m\.region\.group\].*3 face groups"):
        build_manifold(Table({**base, "fit": "plane", "region": {"group": 5}}, "f.toml", "m"))
