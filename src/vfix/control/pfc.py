"""Path following control (App. A): dynamic PFC (39)/(41)/(42) and kinematic PFC (43)/(45).

Both stabilize the TCP on a curve σ_t(θ) in the coordinates ŷ_p = [η1; ξ1; ξ3; ζ] of (37)–(38)
(:class:`vfix.control.path_coordinates.PathCoordinates`: η1 the arc length, ξ1, ξ3 along the
parallel-transport normals e_⊥, e_⋔), with the tangential impedance (42a), hard (ξ^p = Δσ(t),
(34)) or soft ((42b), (42c)) transversal directions and a hard or compliant orientation.
See :mod:`vfix.control.controller` for the sample ordering and the state.
"""

from __future__ import annotations

from typing import Any, ClassVar

from vfix.control.controller import DynamicManifoldController, KinematicManifoldController

__all__ = ["DynamicPFC", "KinematicPFC"]


class DynamicPFC(DynamicManifoldController):
    """Dynamic PFC: τ_d = n − τ_ext + D Ĵ_p⁻¹ (v_p − J̇̂_p q̇) (39), v_p from (41), (42), (26).

    ``DynamicPFC(robot, curve, **options)``: ``curve`` a :class:`vfix.geometry.curve.Curve`
    (C³ for the dynamic law), on new :class:`~vfix.control.path_coordinates.PathCoordinates`
    unless ``coordinates`` is given; Δσ(t) (``deviation``) acts on [ξ1, ξ3]. The options and
    their defaults (soft/soft, as in Example 1; Table III gains) are those of
    :class:`~vfix.control.controller.ManifoldController` and
    :class:`~vfix.control.controller.DynamicManifoldController`.
    """

    name: ClassVar[str] = "dynamic_pfc"
    manifold_k: ClassVar[int] = 1

    def __init__(self, robot: Any, curve: Any, coordinates: Any = None, **options: Any) -> None:
        # the released signature: ``DynamicPFC(robot, curve=...)`` by keyword keeps working
        super().__init__(robot, curve, coordinates, **options)


class KinematicPFC(KinematicManifoldController):
    """Kinematic PFC: q̇_ref = Ĵ_p⁻¹ v_{p,k} (43), v_{p,k} from (45), (42), (32).

    ``KinematicPFC(robot, curve, **options)``: ``curve`` a :class:`vfix.geometry.curve.Curve`
    (C² suffices), on new :class:`~vfix.control.path_coordinates.PathCoordinates` unless
    ``coordinates`` is given; Δσ(t) (``deviation``) acts on [ξ1, ξ3], e.g.
    ``SinusoidalDeviation([0.02, 0], 0.5)`` (Example 3); ``orientation_jacobian="analytic"``
    is Example 2's J_a with the Euler rows of (45). The options and their defaults (hard/hard;
    Table VI gains) are those of :class:`~vfix.control.controller.ManifoldController` and
    :class:`~vfix.control.controller.KinematicManifoldController`.
    """

    name: ClassVar[str] = "kinematic_pfc"
    manifold_k: ClassVar[int] = 1

    def __init__(self, robot: Any, curve: Any, coordinates: Any = None, **options: Any) -> None:
        # the released signature: ``KinematicPFC(robot, curve=...)`` by keyword keeps working
        super().__init__(robot, curve, coordinates, **options)
