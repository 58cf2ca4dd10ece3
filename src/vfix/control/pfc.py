"""Path following control (App. A): dynamic PFC (39)/(41)/(42) and kinematic PFC (43)/(45).

Both stabilize the TCP on a curve σ_t(θ) in the coordinates ŷ_p = [η1; ξ1; ξ3; ζ] of (37)–(38)
(:class:`vfix.control.path_coordinates.PathCoordinates`: η1 the arc length, ξ1, ξ3 along the
parallel-transport normals e_⊥, e_⋔), with the tangential impedance (42a), hard (ξ^p = Δσ(t),
(34)) or soft ((42b), (42c)) transversal directions and a hard or compliant orientation.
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

__all__ = ["DynamicPFC", "KinematicPFC"]

logger = logging.getLogger(__name__)


def _path_coordinates(curve: Any, dt: float, coordinates: Any) -> Any:
    if int(getattr(curve, "k", 0)) != 1:
        raise ConfigurationError(
            f"PFC needs a curve (k = 1), got {curve!r}", name="curve", value=curve
        )
    if coordinates is not None:
        return coordinates
    from vfix.control.path_coordinates import PathCoordinates

    return PathCoordinates(curve, dt)


class DynamicPFC(DynamicManifoldController):
    """Dynamic PFC: τ_d = n − τ_ext + D Ĵ_p⁻¹ (v_p − J̇̂_p q̇) (39), v_p from (41), (42), (26).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        curve: :class:`vfix.geometry.curve.Curve` (C³ for the dynamic law).
        dt: sample time [s] (default 1 ms).
        gains: :class:`DynamicGains` (default Table III; a_ξ acts on ξ1 and ξ3).
        impedance: :class:`Impedance` (default Table IV; the normal impedance acts on ξ1, ξ3).
        transversal: ``"hard"`` or ``"soft"`` (default ``"soft"``, as in Example 1).
        orientation: ``"hard"`` or ``"soft"`` (default ``"soft"``, (25)–(26)).
        orientation_jacobian: ``"geometric"`` (default) or ``"analytic"``.
        deviation: Δσ(t) for [ξ1, ξ3] (dim 2), default 0.
        orientation_reference: σ_r override (default ``curve.orientation``).
        friction_compensation: :class:`FrictionCompensation` (default: friction fed forward
            at the reference joint velocity plus a disturbance observer, docs/equations.md).
        coordinates: a prepared ``PathCoordinates`` (default: a new one).
        ends: behaviour at the domain boundary (:class:`vfix.control.ends.Ends` or a mode
            string; default None: none).
        pull_in: rate-limited pull-in of a hard fixture (:class:`vfix.control.ends.PullIn`).

    Returns of :meth:`step`: joint torques τ_d (6,) [N m].
    """

    name: ClassVar[str] = "dynamic_pfc"

    def __init__(
        self,
        robot: Any,
        curve: Any,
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
            curve,
            _path_coordinates(curve, dt, coordinates),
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


class KinematicPFC(KinematicManifoldController):
    """Kinematic PFC: q̇_ref = Ĵ_p⁻¹ v_{p,k} (43), v_{p,k} from (45), (42), (32).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        curve: :class:`vfix.geometry.curve.Curve` (C² suffices).
        dt: sample time [s] (default 1 ms).
        gains: :class:`KinematicGains` (default Table VI).
        impedance: :class:`Impedance` (default Table IV).
        transversal: ``"hard"`` (default; Examples 2–3) or ``"soft"``.
        orientation: ``"hard"`` (default) or ``"soft"``.
        orientation_jacobian: ``"geometric"`` (default, (32)) or ``"analytic"`` (Example 2's
            J_a with the Euler rows of (45)).
        deviation: Δσ(t) for [ξ1, ξ3] (dim 2), e.g. ``SinusoidalDeviation([0.02, 0], 0.5)``.
        orientation_reference: σ_r override (default ``curve.orientation``).
        coordinates: a prepared ``PathCoordinates`` (default: a new one).
        ends: behaviour at the domain boundary (:class:`vfix.control.ends.Ends` or a mode
            string; default None: none).
        pull_in: rate-limited pull-in of a hard fixture (:class:`vfix.control.ends.PullIn`).

    Returns of :meth:`step`: joint velocity reference q̇_ref (6,) [rad/s].
    """

    name: ClassVar[str] = "kinematic_pfc"

    def __init__(
        self,
        robot: Any,
        curve: Any,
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
            curve,
            _path_coordinates(curve, dt, coordinates),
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
