"""Surface following control (Sec. II): dynamic SFC (17)/(19) and kinematic SFC (29)/(31).

Both stabilize the TCP on a surface σ_t(θ), θ ∈ R², in the coordinates ŷ_s = [η (2); ξ1; ζ]
of (12)–(14) (:class:`vfix.control.surface_coordinates.SurfaceCoordinates`), with the
tangential impedance (23a), a hard (ξ^p = Δσ(t), (35)) or soft (23b) transversal direction
and a hard or compliant orientation ((25)–(27), (32)–(33), or the Euler rows with J_a).
See :mod:`vfix.control.controller` for the sample ordering and the state.
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

from vfix.control.controller import (
    DynamicManifoldController,
    KinematicManifoldController,
    OrientationJacobian,
    OrientationMode,
    TransversalMode,
)
from vfix.control.gains import DynamicGains, FrictionCompensation, Impedance, KinematicGains
from vfix.errors import ConfigurationError

__all__ = ["DynamicSFC", "KinematicSFC"]

logger = logging.getLogger(__name__)


def _surface_coordinates(surface: Any, dt: float, coordinates: Any) -> Any:
    if int(getattr(surface, "k", 0)) != 2:
        raise ConfigurationError(
            f"SFC needs a surface (k = 2), got {surface!r}", name="surface", value=surface
        )
    if coordinates is not None:
        return coordinates
    from vfix.control.surface_coordinates import SurfaceCoordinates

    return SurfaceCoordinates(surface, dt)


class DynamicSFC(DynamicManifoldController):
    """Dynamic SFC: τ_d = n − τ_ext + D Ĵ_s⁻¹ (v_s − J̇̂_s q̇) (17), v_s from (19), (23), (26).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        surface: :class:`vfix.geometry.surface.Surface` (C³ for the dynamic law).
        dt: sample time [s] (default 1 ms).
        gains: :class:`DynamicGains` (default Table III, with the integral terms).
        impedance: :class:`Impedance` (default Table IV).
        transversal: ``"hard"`` or ``"soft"`` (default ``"soft"``, as in Sec. IV).
        orientation: ``"hard"`` or ``"soft"`` (default ``"soft"``, (25)–(26)).
        orientation_jacobian: ``"geometric"`` (default) or ``"analytic"``.
        deviation: Δσ(t) for ξ1 (dim 1), default 0.
        orientation_reference: σ_r override (default ``surface.orientation``).
        friction_compensation: :class:`FrictionCompensation` (default: friction fed forward
            at the reference joint velocity plus a disturbance observer, docs/equations.md).
        coordinates: a prepared ``SurfaceCoordinates`` (default: a new one).
        ends: behaviour at the domain boundary (:class:`vfix.control.ends.Ends` or a mode
            string; default None: none).
        pull_in: rate-limited pull-in of a hard fixture (:class:`vfix.control.ends.PullIn`).

    Returns of :meth:`step`: joint torques τ_d (6,) [N m].
    """

    name: ClassVar[str] = "dynamic_sfc"

    def __init__(
        self,
        robot: Any,
        surface: Any,
        *,
        dt: float = 1e-3,
        gains: DynamicGains | None = None,
        impedance: Impedance | None = None,
        transversal: TransversalMode = "soft",
        orientation: OrientationMode = "soft",
        orientation_jacobian: OrientationJacobian = "geometric",
        deviation: Any = None,
        orientation_reference: Any = None,
        coordinates: Any = None,
        friction_compensation: FrictionCompensation | None = None,
        ends: Any = None,
        pull_in: Any = None,
    ) -> None:
        super().__init__(
            robot,
            surface,
            _surface_coordinates(surface, dt, coordinates),
            gains=gains,
            friction_compensation=friction_compensation,
            dt=dt,
            impedance=impedance,
            transversal=transversal,
            orientation=orientation,
            orientation_jacobian=orientation_jacobian,
            deviation=deviation,
            orientation_reference=orientation_reference,
            ends=ends,
            pull_in=pull_in,
        )


class KinematicSFC(KinematicManifoldController):
    """Kinematic SFC: q̇_ref = Ĵ_s⁻¹ v_{s,k} (29), v_{s,k} from (31), (23), (32).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        surface: :class:`vfix.geometry.surface.Surface` (C² suffices).
        dt: sample time [s] (default 1 ms).
        gains: :class:`KinematicGains` (default Table VI; Example 4 uses
            ``KinematicGains.paper_table7()``).
        impedance: :class:`Impedance` (default Table IV).
        transversal: ``"hard"`` (default, ξ^p = Δσ(t)) or ``"soft"``.
        orientation: ``"hard"`` (default) or ``"soft"``.
        orientation_jacobian: ``"geometric"`` (default, (32)) or ``"analytic"`` (J_a rows).
        deviation: Δσ(t) for ξ1 (dim 1), default 0.
        orientation_reference: σ_r override (default ``surface.orientation``).
        coordinates: a prepared ``SurfaceCoordinates`` (default: a new one).
        ends: behaviour at the domain boundary (:class:`vfix.control.ends.Ends` or a mode
            string; default None: none).
        pull_in: rate-limited pull-in of a hard fixture (:class:`vfix.control.ends.PullIn`).

    Returns of :meth:`step`: joint velocity reference q̇_ref (6,) [rad/s].
    """

    name: ClassVar[str] = "kinematic_sfc"

    def __init__(
        self,
        robot: Any,
        surface: Any,
        *,
        dt: float = 1e-3,
        gains: KinematicGains | None = None,
        impedance: Impedance | None = None,
        transversal: TransversalMode = "hard",
        orientation: OrientationMode = "hard",
        orientation_jacobian: OrientationJacobian = "geometric",
        deviation: Any = None,
        orientation_reference: Any = None,
        coordinates: Any = None,
        ends: Any = None,
        pull_in: Any = None,
    ) -> None:
        super().__init__(
            robot,
            surface,
            _surface_coordinates(surface, dt, coordinates),
            gains=gains,
            dt=dt,
            impedance=impedance,
            transversal=transversal,
            orientation=orientation,
            orientation_jacobian=orientation_jacobian,
            deviation=deviation,
            orientation_reference=orientation_reference,
            ends=ends,
            pull_in=pull_in,
        )
