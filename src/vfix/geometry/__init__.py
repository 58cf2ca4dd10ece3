"""Manifolds (curves and surfaces), closest-point projection and rotations (Sec. II-A, App. A/B)."""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        # base classes and results
        "Curve": ".curve",
        "CurveProjection": ".curve",
        "Surface": ".surface",
        "SurfaceJet": ".surface",
        "SurfaceProjection": ".surface",
        "Orientation": ".orientation",
        "ConstantOrientation": ".orientation",
        "FunctionOrientation": ".orientation",
        # curves
        "Line": ".line",
        "Circle": ".circle",
        "Helix": ".helix",
        "CubicSplineCurve": ".spline_curve",
        "PiecewiseCubicCurve": ".spline_curve",
        # surfaces
        "Plane": ".plane",
        "Sphere": ".sphere",
        "Cylinder": ".cylinder",
        "Paraboloid": ".paraboloid",
        "GraphSurface": ".graph_surface",
        "RevolutionSurface": ".revolution",
        "BSplineSurface": ".bspline_surface",
        # fitted to data
        "FitReport": ".fitting",
        "fit_curve": ".fitting",
        "fit_surface": ".fitting",
        "fit_plane": ".fitting",
        "fit_sphere": ".fitting",
        "fit_cylinder": ".fitting",
    },
)
