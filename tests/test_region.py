"""Forbidden regions (patches, edges, vertices, signed distance) and the fast patch query."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, InvalidGeometry
from vfix.fixtures.patch_query import (
    KIND_CELLS,
    KIND_CYLINDER,
    KIND_PLANE,
    KIND_SPHERE,
    PatchQuery,
    patch_bound,
)
from vfix.fixtures.region import DEFAULT_D_FR, DEFAULT_F_FR, ForbiddenRegion, Patch, Translation
from vfix.geometry import BSplineSurface, Circle, Cylinder, Line, Paraboloid, Plane, Sphere


# ------------------------------------------------------------------ patches and regions
def test_patch_rejects_a_feasible_side_other_than_plus_minus_one():
    with pytest.raises(ConfigurationError, match="feasible_side"):
        Patch(Plane([0, 0, 0], [0, 0, 1]), 0)
    with pytest.raises(ConfigurationError, match="Surface"):
        Patch(Circle([0, 0, 0], 1.0))


def test_patch_signed_distance_is_side_times_xi_and_inf_beyond_a_bounded_patch():
    plane = Plane([0, 0, 0.7], [0, 0, 1], bounds=[[-0.1, 0.1], [-0.1, 0.1]])
    up, down = Patch(plane, +1), Patch(plane, -1)
    assert up.signed_distance([0.01, 0.02, 0.75]) == pytest.approx(0.05, abs=1e-15)
    assert down.signed_distance([0.01, 0.02, 0.75]) == pytest.approx(-0.05, abs=1e-15)
    assert up.signed_distance([0.5, 0.0, 0.75]) == math.inf  # beyond the rectangle


def test_example4_region_has_the_two_circles_of_the_paper_and_no_vertex():
    reg = ForbiddenRegion.example4()
    assert reg.names == ("cylinder", "floor", "dome")
    assert reg.d_fr == DEFAULT_D_FR and reg.f_fr == DEFAULT_F_FR
    radii = sorted(e.curve.radius for e in reg.edges)
    assert radii == pytest.approx([0.076, 0.2], abs=1e-12)
    for e in reg.edges:
        assert isinstance(e.curve, Circle)
        assert e.curve.center[2] == pytest.approx(0.7, abs=1e-12)
    assert reg.vertices == ()
    assert [e.name for e in reg.edges] == ["cylinder|floor", "floor|dome"]


def test_example4_signed_distance_at_known_points():
    reg = ForbiddenRegion.example4()
    start = np.array([1.094, 0.02, 1.077])  # the paper's start point, 5 mm inside the wall
    assert reg.signed_distance(start) == pytest.approx(0.2 - math.hypot(0.194, 0.02), abs=1e-12)
    assert reg.signed_distance([0.8, 0.0, 0.69]) == pytest.approx(-0.01, abs=1e-12)  # below floor
    assert reg.signed_distance([0.95, 0.0, 0.85]) < 0.0  # inside the dome
    assert reg.signed_distance([0.95, 0.0, 0.91]) == pytest.approx(0.01, abs=1e-9)  # above apex
    assert reg.signed_distance([1.12, 0.0, 0.9]) == pytest.approx(-0.02, abs=1e-12)  # outside


def test_box_corner_signed_distance_is_the_smallest_coordinate_in_the_corner_frame():
    rng = np.random.default_rng(2)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    c = np.array([0.9, 0.1, 0.8])
    reg = ForbiddenRegion.box_corner(c, R)
    assert len(reg.edges) == 3 and len(reg.vertices) == 1
    assert np.allclose(reg.vertices[0].point, c, atol=1e-12)
    pts = c + rng.uniform(-0.1, 0.3, size=(40, 3)) @ R
    sd = reg.signed_distances(pts)
    local = (pts - c) @ R.T
    assert np.allclose(sd, local.min(axis=1), atol=1e-12)
    for e in reg.edges:
        assert isinstance(e.curve, Line)


def test_box_corner_set_penetration_is_the_distance_to_the_feasible_octant():
    """Feasible: all corner-frame coordinates >= 0, so the distance to the set is the norm of
    the negative coordinates: a at a face, a√2 at an edge, a√3 at the corner (per face: a)."""
    rng = np.random.default_rng(5)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    c = np.array([0.9, 0.1, 0.8])
    reg = ForbiddenRegion.box_corner(c, R)
    a = 3e-5
    for local, expected in (
        ([-a, -a, -a], a * math.sqrt(3.0)),
        ([-a, -a, 0.02], a * math.sqrt(2.0)),
        ([-a, -2 * a, 0.0], a * math.sqrt(5.0)),
        ([0.01, -a, 0.03], a),
        ([0.01, 0.02, 0.03], 0.0),
    ):
        p = c + np.array(local) @ R
        assert reg.penetration_depth(p) == pytest.approx(expected, rel=1e-9, abs=1e-15)
    local = rng.uniform(-1e-3, 1e-2, size=(200, 3))
    pts = c + local @ R
    expected = np.linalg.norm(np.minimum(local, 0.0), axis=1)
    depth = reg.penetration_depths(pts)
    assert np.allclose(depth, expected, rtol=1e-9, atol=1e-15)
    assert np.all(depth >= np.maximum(-reg.signed_distances(pts), 0.0) - 1e-15)


def test_example4_set_penetration_at_the_wall_floor_edge_is_the_distance_to_the_edge_circle():
    reg = ForbiddenRegion.example4()
    for dr, dz, expected in (
        (3e-5, 4e-5, 5e-5),  # outside the wall and below the floor: nearest is the circle
        (3e-5, -0.01, 3e-5),  # outside the wall only
        (-0.01, 4e-5, 4e-5),  # below the floor only
    ):
        ang = 0.7
        r = 0.2 + dr
        p = np.array([0.9 + r * math.cos(ang), r * math.sin(ang), 0.7 - dz])
        assert reg.penetration_depth(p) == pytest.approx(expected, rel=1e-6)


def test_example4_set_penetration_agrees_with_a_constrained_nearest_point_search():
    """Independent check: min ‖x − p‖ over the feasible set (SLSQP on the patches' signed
    distances), at points that penetrate the floor and the dome near their edge circle."""
    from scipy.optimize import minimize

    reg = ForbiddenRegion.example4()
    rng = np.random.default_rng(7)
    ratios = []
    for _ in range(12):
        ang = rng.uniform(0.0, 2.0 * math.pi)
        r = 0.076 - rng.uniform(0.0, 5e-5)  # just inside the dome's base circle
        p = np.array([0.95 + r * math.cos(ang), r * math.sin(ang), 0.7 - rng.uniform(0, 5e-5)])
        depth = reg.penetration_depth(p)
        assert depth > 0.0
        h = 1e-4  # search in units of 0.1 mm: x = p + h u

        def feasible(u, k, p=p, h=h):
            return reg.patches[k].signed_distance(p + h * u) / h

        cons = [{"type": "ineq", "fun": feasible, "args": (k,)} for k in range(3)]
        u0 = np.array([math.cos(ang), math.sin(ang), 1.0]) * 2.0
        res = minimize(
            lambda u: float(u @ u), u0, constraints=cons, method="SLSQP",
            options={"ftol": 1e-12, "maxiter": 200},
        )  # fmt: skip
        assert res.success
        assert depth == pytest.approx(h * float(np.linalg.norm(res.x)), rel=1e-4)
        ratios.append(depth / -reg.signed_distance(p))
    assert min(ratios) >= 1.0 - 1e-12
    assert sum(r > 1.05 for r in ratios) >= 6  # most are deeper as a set than per face


def test_region_rejects_duplicate_names_and_bad_edges():
    p = Plane([0, 0, 0], [0, 0, 1])
    with pytest.raises(ConfigurationError, match="unique"):
        ForbiddenRegion([Patch(p, 1, "a"), Patch(p, 1, "a")], edges=())
    with pytest.raises(ConfigurationError, match="no patch named"):
        ForbiddenRegion([Patch(p, 1, "a")], edges=[("a", "b", Circle([0, 0, 0], 1.0))])
    with pytest.raises(ConfigurationError, match="d_fr"):
        ForbiddenRegion([p], edges=(), d_fr=0.0)
    with pytest.raises(InvalidGeometry, match="orthonormal"):
        ForbiddenRegion.box_corner([0, 0, 0], np.ones((3, 3)))


def test_translation_offset_and_rate_for_velocity_and_function_forms():
    tr = Translation([0.1, 0.0, -0.2], offset=[0.0, 0.01, 0.0], t0=1.0)
    d, v = tr(3.0)
    assert np.allclose(d, [0.2, 0.01, -0.4]) and np.allclose(v, [0.1, 0.0, -0.2])
    assert tr.max_speed == pytest.approx(math.hypot(0.1, 0.2))
    fn = Translation(function=lambda t: np.array([0.0, 0.0, 0.02 * math.sin(2.0 * t)]))
    d, v = fn(0.3)
    assert d[2] == pytest.approx(0.02 * math.sin(0.6))
    assert v[2] == pytest.approx(0.04 * math.cos(0.6), rel=1e-7)
    with pytest.raises(ConfigurationError, match="exactly one"):
        Translation()


def test_explicit_edge_between_patches_with_different_motions_is_rejected():
    a = Patch(Plane([0, 0, 0], [1, 0, 0]), 1, "a", motion=Translation([0.0, 0.0, 0.1]))
    b = Patch(Plane([0, 0, 0], [0, 0, 1]), 1, "b")
    line = Line([0, -1, 0], [0, 1, 0])
    with pytest.raises(ConfigurationError, match="different motions"):
        ForbiddenRegion([a, b], edges=[("a", "b", line)], vertices=())
    assert ForbiddenRegion([a, b]).edges == ()  # automatic edges skip such pairs


def test_moving_patch_signed_distance_follows_the_translation():
    tr = Translation([0.0, 0.0, 0.05])
    patch = Patch(Plane([0, 0, 0.7], [0, 0, 1]), +1, motion=tr)
    assert patch.signed_distance([0.0, 0.0, 0.8], t=0.0) == pytest.approx(0.1)
    assert patch.signed_distance([0.0, 0.0, 0.8], t=1.0) == pytest.approx(0.05)


# ------------------------------------------------------------------ bounds and the query
def _random_patches(M: int, rng: np.random.Generator) -> list[Patch]:
    out = []
    for i in range(M):
        c = rng.uniform([0.6, -0.3, 0.6], [1.2, 0.3, 1.2])
        k = i % 5
        if k == 0:
            s = Plane(c, rng.normal(size=3), bounds=[[-0.05, 0.05], [-0.03, 0.04]])
        elif k == 1:
            s = Sphere(c, rng.uniform(0.02, 0.08))
        elif k == 2:
            g = np.zeros((4, 4, 3))
            for a in range(4):
                for b in range(4):
                    g[a, b] = c + np.array([0.03 * a, 0.03 * b, 0.01 * rng.normal()])
            s = BSplineSurface(g)
        elif k == 3:
            s = Cylinder(c, rng.normal(size=3), 0.03, height=0.08)
        else:
            s = Paraboloid(c, rng.normal(size=3), 20.0, [[-0.04, 0.04], [-0.04, 0.04]])
        out.append(Patch(s, +1))
    return out


def _true_distance(patch: Patch, y: np.ndarray) -> float:
    pr = patch.surface.closest_point(y)  # global search
    return float(np.linalg.norm(y - pr.point))


class _Oracle:
    """Ground truth 'which patches are within r of y': a KD-tree of dense samples of every
    patch (spacing δ) preselects the patches with a sample within r + δ (a superset, since
    every surface point is within δ of a sample), then the global projection decides."""

    def __init__(self, patches: list[Patch], n: int = 40) -> None:
        from scipy.spatial import cKDTree

        self.patches = patches
        pts, owner, self.delta = [], [], 0.0
        for i, patch in enumerate(patches):
            s = patch.surface
            lo, hi = np.nan_to_num(s.domain, posinf=0.05, neginf=-0.05).T
            g1, g2 = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
            P = s.points(np.column_stack([g1.ravel(), g2.ravel()])).reshape(n, n, 3)
            gaps = max(
                np.linalg.norm(np.diff(P, axis=0), axis=2).max(),
                np.linalg.norm(np.diff(P, axis=1), axis=2).max(),
            )
            self.delta = max(self.delta, float(gaps))
            pts.append(P.reshape(-1, 3))
            owner.append(np.full(n * n, i))
        self.owner = np.concatenate(owner)
        self.tree = cKDTree(np.vstack(pts))

    def within(self, y: np.ndarray, r: float) -> dict[int, float]:
        cand = {int(self.owner[k]) for k in self.tree.query_ball_point(y, r + self.delta)}
        out = {}
        for i in cand:
            d = _true_distance(self.patches[i], y)
            if d < r:
                out[i] = d
        return out


def test_patch_bounds_use_closed_forms_or_cells_by_surface_type():
    assert patch_bound(Plane([0, 0, 0], [0, 0, 1])).kind == KIND_PLANE
    assert patch_bound(Sphere([0, 0, 0], 1.0)).kind == KIND_SPHERE
    assert patch_bound(Cylinder([0, 0, 0], [0, 0, 1], 1.0)).kind == KIND_CYLINDER
    dome = Paraboloid([0, 0, 1], [0, 0, -1], 30.0, [[-0.1, 0.1], [-0.1, 0.1]])
    assert patch_bound(dome).kind == KIND_CELLS


def test_patch_lower_bounds_never_exceed_the_true_distance():
    rng = np.random.default_rng(5)
    patches = _random_patches(25, rng)
    for patch in patches:
        b = patch_bound(patch.surface)
        for _ in range(12):
            y = rng.uniform([0.5, -0.4, 0.5], [1.3, 0.4, 1.3])
            assert b.lower_bound(y) <= _true_distance(patch, y) + 1e-12
        # points right on the surface: the bound is (almost) zero
        lo, hi = np.nan_to_num(patch.surface.domain, posinf=0.05, neginf=-0.05).T
        th = rng.uniform(lo, hi)
        assert b.lower_bound(patch.surface.point_at(th)) <= 1e-12


@pytest.mark.parametrize("M", [50, 200])
def test_query_never_prunes_a_patch_within_the_threshold_on_random_walks(M):
    rng = np.random.default_rng(M)
    patches = _random_patches(M, rng)
    thr = 3e-3
    q = PatchQuery(patches, thr)
    y = np.array([0.9, 0.0, 0.9])
    q.reset(y, 0.0)
    oracle = _Oracle(patches)
    hits = 0
    for _ in range(8):  # walks towards random points near random patches
        j = int(rng.integers(M))
        s = patches[j].surface
        lo, hi = np.nan_to_num(s.domain, posinf=0.03, neginf=-0.03).T
        target = s.point_at(rng.uniform(lo, hi)) + 0.005 * rng.normal(size=3)
        start = y.copy()
        for k in range(240):
            y = start + (target - start) * min(1.0, (k + 1) / 200)
            near = set(q.update(y, 0.0))
            if k % 2:
                continue
            for i, d in oracle.within(y, thr).items():
                hits += 1
                assert i in near, f"patch {i} at {d:.2e} m pruned"
                if q.bounds[i].analytic:
                    assert q.dist[i] == pytest.approx(d, abs=1e-12)
    assert hits > 10  # the walks do come close to patches


def test_query_work_per_sample_is_small_for_many_far_patches():
    rng = np.random.default_rng(9)
    patches = _random_patches(200, rng)
    q = PatchQuery(patches, 3e-3)
    y = np.array([0.9, 0.0, 0.9])
    q.reset(y, 0.0)
    bounded = []
    for k in range(300):  # slow motion (0.1 m/s): few patches come due per sample
        y = y + np.array([1e-4, 0.0, 0.0])
        q.update(y, k * 1e-3)
        bounded.append(q.n_bounded)
    assert np.mean(bounded) < 2.0  # versus 200 evaluations per sample without the schedule
    assert q.travel == pytest.approx(0.03, rel=1e-9)


def test_query_tracks_a_moving_patch_in_its_own_frame():
    tr = Translation([0.0, 0.0, 0.1])
    patch = Patch(Plane([0, 0, 0.7], [0, 0, 1]), +1, motion=tr)
    q = PatchQuery([patch], 2e-3)
    y = np.array([0.9, 0.0, 0.75])
    q.reset(y, 0.0)
    assert q.near == []
    for k in range(1, 600):
        q.update(y, k * 1e-3)
        if q.near:
            break
    t_near = k * 1e-3
    assert t_near == pytest.approx(0.5 - 0.02, abs=2e-3)  # 50 mm at 0.1 m/s, threshold 2 mm
    assert q.dist[0] == pytest.approx(0.05 - 0.1 * t_near, abs=1e-12)
    assert np.allclose(q.velocity[0], [0.0, 0.0, 0.1])
