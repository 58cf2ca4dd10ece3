"""Surface following control (Sec. II): dynamic SFC (17)/(19) and kinematic SFC (29)/(31).

Both stabilize the TCP on a surface σ_t(θ), θ ∈ R², in the coordinates ŷ_s = [η (2); ξ1; ζ]
of (12)–(14) (:class:`vfix.control.surface_coordinates.SurfaceCoordinates`), with the
tangential impedance (23a), a hard (ξ^p = Δσ(t), (35)) or soft (23b) transversal direction
and a hard or compliant orientation ((25)–(27), (32)–(33), or the Euler rows with J_a).
See :mod:`vfix.control.controller` for the sample ordering and the state.
"""

from __future__ import annotations

from typing import Any, ClassVar

from vfix.control.controller import DynamicManifoldController, KinematicManifoldController

__all__ = ["DynamicSFC", "KinematicSFC"]


class DynamicSFC(DynamicManifoldController):
    """Dynamic SFC: τ_d = n − τ_ext + D Ĵ_s⁻¹ (v_s − J̇̂_s q̇) (17), v_s from (19), (23), (26).

    ``DynamicSFC(robot, surface, **options)``: ``surface`` a
    :class:`vfix.geometry.surface.Surface` (C³ for the dynamic law), on new
    :class:`~vfix.control.surface_coordinates.SurfaceCoordinates` unless ``coordinates`` is
    given; Δσ(t) (``deviation``) acts on ξ1. The options and their defaults (soft/soft, as in
    Sec. IV; Table III gains with the integral terms) are those of
    :class:`~vfix.control.controller.ManifoldController` and
    :class:`~vfix.control.controller.DynamicManifoldController`.
    """

    name: ClassVar[str] = "dynamic_sfc"
    manifold_k: ClassVar[int] = 2

    def __init__(self, robot: Any, surface: Any, coordinates: Any = None, **options: Any) -> None:
        # the released signature: ``DynamicSFC(robot, surface=...)`` by keyword keeps working
        super().__init__(robot, surface, coordinates, **options)


class KinematicSFC(KinematicManifoldController):
    """Kinematic SFC: q̇_ref = Ĵ_s⁻¹ v_{s,k} (29), v_{s,k} from (31), (23), (32).

    ``KinematicSFC(robot, surface, **options)``: ``surface`` a
    :class:`vfix.geometry.surface.Surface` (C² suffices), on new
    :class:`~vfix.control.surface_coordinates.SurfaceCoordinates` unless ``coordinates`` is
    given; Δσ(t) (``deviation``) acts on ξ1. The options and their defaults (hard/hard; Table VI
    gains, Example 4 uses ``KinematicGains.paper_table7()``) are those of
    :class:`~vfix.control.controller.ManifoldController` and
    :class:`~vfix.control.controller.KinematicManifoldController`.
    """

    name: ClassVar[str] = "kinematic_sfc"
    manifold_k: ClassVar[int] = 2

    def __init__(self, robot: Any, surface: Any, coordinates: Any = None, **options: Any) -> None:
        # the released signature: ``KinematicSFC(robot, surface=...)`` by keyword keeps working
        super().__init__(robot, surface, coordinates, **options)
