"""Meshes (STL/OBJ/PLY) as fit data: loading, region selection, point sampling.

Loading uses trimesh, an optional dependency: ``pip install 'vfix[mesh]'``. Regions are face
index arrays, selected by a bounding box, by a seed point and radius, or as *face groups*:
the connected sets of faces whose neighbours meet at a dihedral angle below a threshold
(:func:`face_groups` — the smooth pieces of a CAD part, split at its sharp edges). A region is
turned into points by area-weighted sampling of its triangles (CAD exports have large flat
triangles next to tiny ones; their vertices alone are a very uneven sample), which the fits
of :mod:`vfix.geometry.fitting` take.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import InvalidGeometry, MissingDependency

__all__ = [
    "face_groups",
    "load_mesh",
    "region_faces",
    "sample_faces",
]


def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError as exc:
        raise MissingDependency(
            "meshes need trimesh, an optional dependency: pip install 'vfix[mesh]'"
        ) from exc
    return trimesh


def load_mesh(path: str | Path) -> Any:
    """Load a triangle mesh (STL, OBJ, PLY, … — whatever trimesh reads) as a
    ``trimesh.Trimesh`` (a multi-body scene is merged into one mesh). Units as in the file
    (vfix expects metres: scale a millimetre export with ``mesh.apply_scale(1e-3)``).

    Raises:
        MissingDependency: trimesh is not installed (extra ``vfix[mesh]``).
        InvalidGeometry: the file does not exist or holds no triangles.
    """
    trimesh = _trimesh()
    p = Path(path)
    if not p.is_file():
        raise InvalidGeometry(f"mesh file not found: {str(p)!r}", name="path", value=str(p))
    try:
        mesh = trimesh.load(p, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InvalidGeometry(f"cannot read mesh {str(p)!r}: {exc}", name="path",
                              value=str(p)) from exc  # fmt: skip
    if len(getattr(mesh, "faces", ())) == 0:
        raise InvalidGeometry(f"mesh {str(p)!r} holds no triangles", name="path", value=str(p))
    return mesh


def region_faces(
    mesh: Any,
    *,
    box: Any = None,
    seed: Any = None,
    radius: float | None = None,
    faces: Any = None,
) -> np.ndarray:
    """Indices of the faces in a region: all faces whose centroid lies in ``box``
    ([[xmin, ymin, zmin], [xmax, ymax, zmax]] [m]) and within ``radius`` of ``seed`` (3,)
    [m], intersected with the given ``faces`` (a face group); all faces if nothing is given.

    Raises:
        InvalidGeometry: bad shapes, a seed without a radius, or an empty region.
    """
    c = np.asarray(mesh.triangles_center)
    keep = np.ones(len(c), dtype=bool)
    if faces is not None:
        idx = np.asarray(faces, dtype=int).ravel()
        if idx.size and (idx.min() < 0 or idx.max() >= len(c)):
            raise InvalidGeometry(f"faces must be indices in [0, {len(c)}), got {idx.min()}.."
                                  f"{idx.max()}", name="faces", value=faces)  # fmt: skip
        mask = np.zeros(len(c), dtype=bool)
        mask[idx] = True
        keep &= mask
    if box is not None:
        b = np.asarray(box, dtype=float)
        if b.shape != (2, 3) or not np.all(b[0] <= b[1]):
            raise InvalidGeometry(f"box must be [[xmin, ymin, zmin], [xmax, ymax, zmax]], got "
                                  f"{box!r}", name="box", value=box)  # fmt: skip
        keep &= np.all((c >= b[0]) & (c <= b[1]), axis=1)
    if (seed is None) != (radius is None):
        raise InvalidGeometry("seed and radius go together (a ball around the seed point)",
                              name="radius", value=radius)  # fmt: skip
    if seed is not None:
        s = np.asarray(seed, dtype=float)
        if s.shape != (3,) or not (radius is not None and math.isfinite(radius) and radius > 0):
            raise InvalidGeometry(f"seed must be (3,) and radius > 0, got {seed!r}, {radius!r}",
                                  name="seed", value=seed)  # fmt: skip
        keep &= np.linalg.norm(c - s, axis=1) <= radius
    out = np.flatnonzero(keep)
    if out.size == 0:
        raise InvalidGeometry("the region selects no faces of the mesh; widen the box/radius "
                              f"(mesh bounds {np.asarray(mesh.bounds).tolist()})",
                              name="region", value=None)  # fmt: skip
    return out


def face_groups(mesh: Any, angle: float = 20.0, min_faces: int = 1) -> list[np.ndarray]:
    """The mesh's smooth pieces: connected components of faces whose shared edges have a
    dihedral angle below ``angle`` [deg], largest (by area) first; components with fewer than
    ``min_faces`` faces are dropped."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    adj = np.asarray(mesh.face_adjacency)
    ang = np.degrees(np.asarray(mesh.face_adjacency_angles))
    smooth = adj[ang < angle]
    n = len(mesh.faces)
    g = sp.coo_matrix((np.ones(len(smooth)), (smooth[:, 0], smooth[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    area = np.asarray(mesh.area_faces)
    groups = [np.flatnonzero(labels == k) for k in np.unique(labels)]
    groups = [gr for gr in groups if len(gr) >= min_faces]
    groups.sort(key=lambda gr: -float(area[gr].sum()))
    return groups


def sample_faces(mesh: Any, faces: Any, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points sampled uniformly by area on the given faces, and the faces' outward
    normals there: (n, 3) [m], (n, 3). Deterministic for a given ``seed``."""
    idx = np.asarray(faces, dtype=int).ravel()
    tri = np.asarray(mesh.triangles)[idx]
    area = np.asarray(mesh.area_faces)[idx]
    if not area.sum() > 0:
        raise InvalidGeometry("the selected faces have zero area", name="faces", value=faces)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(idx), size=int(n), p=area / area.sum())
    r1, r2 = rng.random(int(n)), rng.random(int(n))
    s = np.sqrt(r1)
    a, b, c = tri[pick, 0], tri[pick, 1], tri[pick, 2]
    pts = (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c
    return pts, np.asarray(mesh.face_normals)[idx][pick]
