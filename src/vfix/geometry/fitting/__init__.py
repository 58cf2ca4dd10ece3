"""Manifolds fitted to data: smooth paths from ordered point sequences (a taught seam, a
recorded trajectory), bicubic B-spline surfaces and primitives (plane, sphere, cylinder) from
point clouds and mesh regions. Every fitted manifold carries ``fit_report``
(:class:`FitReport`): per-point residuals, inliers, the noise level, RMS and max."""

from vfix.geometry.fitting.curve_fit import estimate_noise, fit_curve
from vfix.geometry.fitting.mesh import face_groups, load_mesh, region_faces, sample_faces
from vfix.geometry.fitting.primitives import fit_cylinder, fit_plane, fit_sphere, point_normals
from vfix.geometry.fitting.report import FitReport
from vfix.geometry.fitting.surface_fit import fit_surface, plane_frame

__all__ = [
    "FitReport",
    "estimate_noise",
    "face_groups",
    "fit_curve",
    "fit_cylinder",
    "fit_plane",
    "fit_sphere",
    "fit_surface",
    "load_mesh",
    "plane_frame",
    "point_normals",
    "region_faces",
    "sample_faces",
]
