"""What a manifold law does at the boundary of its domain, and how a hard fixture pulls in.

An open path has two ends and a bounded surface patch has edges; beyond them the closest
point is the end point (the edge), so the transversal coordinates ξ alone do not notice a tool
that slides off the manifold through its end. :class:`Ends` chooses the behaviour there, per
fixture; the law acts in the tangential coordinates η (the kernel is
:func:`vfix.control.law_kernels.nb_ends_rows`):

* ``"stop"``: an end stop. The tangential reference η^p of the impedance (23a)/(42a) is
  limited, at every sample, to a speed toward the end of at most
  ``b(d) = (a/λ)(√(1 + 2λ²d/a) − 1)`` (d the distance of η^p to the end): ≈ λd near the end,
  an exponential approach that never crosses it; ≈ √(2ad) farther away, a braking with a
  deceleration of at most ``a`` = ``max_deceleration``. The velocity of η^p stays continuous
  (no jolt), and the position law (19)/(41) or (31)/(45) pulls the TCP onto η^p with its own
  linear error dynamics, so the stop is stable by construction — the same design as the
  rest of the law. Beyond the end (started there, or pushed by more than the position loop
  holds) η^p returns at λ·distance, at most ``return_speed``.
* ``"spring"``: a soft end: beyond the end the reference feels an end spring
  ``−k_e p − d_e ṗ`` (p [m] how far η^p is past the end) added to the tangential impedance.
* ``"release"``: beyond the end the fixture lets go: the transversal rows become free (no
  spring, the tangential mass and damping), taken over bumplessly from the measured ξ, ξ̇;
  the law reports mode ``"released"``. When the TCP is ``hysteresis`` inside the domain
  again the fixture re-captures it through the rate-limited pull-in of :class:`PullIn`.
* ``"none"``: the plain law (η saturates at the ends; what the paper's laws do).

For a path the distances to the ends are arc lengths (the path is continued along its end
tangents, :class:`~vfix.control.path_coordinates.PathCoordinates` ``extend``); for a surface
they are the distances to the edges of the parameter domain in the tangent plane (θ* is
continued beyond the edge in the tangent plane), per θ-direction, metric-scaled:
(θ_v − θ_lo)‖σ_θ1‖ and (θ_v − θ_lo)·U22 of Υ (7); a corner limits both.

:class:`PullIn`: a hard fixture whose TCP starts (or is re-captured) off the manifold does
not snap onto it with the position loop's gain (a_ξ·offset, e.g. 15 s⁻¹ × 50 mm = 0.75 m/s):
the transversal reference starts at the measured ξ and its offset o = ξ^p − ξ^d follows
ȯ → −λ_p o, limited to ``speed`` in norm and to ``acceleration``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vfix._validate import as_positive
from vfix.errors import ConfigurationError

__all__ = ["END_MODES", "Ends", "PullIn", "as_ends", "as_pull_in"]

END_MODES = ("stop", "release", "spring", "none")


@dataclass(frozen=True)
class Ends:
    """Behaviour at the ends of an open path / the edges of a bounded surface.

    Attributes:
        mode: ``"stop"``, ``"release"``, ``"spring"`` or ``"none"`` (module docstring).
        rate: λ_e [1/s] of the stop's final approach (and of the return from beyond);
            λ_e·dt must be ≤ 0.5.
        max_deceleration: a_e [m/s²], the largest braking of the reference in the stop.
        return_speed: v_e [m/s], the largest speed of the reference back into the domain.
        stiffness: k_e [N/m] of the end spring (``"spring"``).
        damping: d_e [N s/m] of the end spring (``"spring"``).
        hysteresis: [m] how far inside the TCP must be again before a released fixture
            re-captures it (``"release"``).
    """

    mode: str = "stop"
    rate: float = 40.0
    max_deceleration: float = 10.0
    return_speed: float = 0.05
    stiffness: float = 2000.0
    damping: float = 100.0
    hysteresis: float = 1e-3

    def __post_init__(self) -> None:
        if self.mode not in END_MODES:
            raise ConfigurationError(
                f"ends must be one of {END_MODES}, got {self.mode!r}", name="ends", value=self.mode
            )
        for name in ("rate", "max_deceleration", "return_speed", "stiffness", "damping"):
            object.__setattr__(self, name, as_positive(getattr(self, name), f"ends.{name}"))
        h = float(self.hysteresis)
        if not (math.isfinite(h) and h >= 0.0):
            raise ConfigurationError(
                f"ends.hysteresis must be a distance >= 0 [m], got {self.hysteresis!r}",
                name="ends.hysteresis",
                value=self.hysteresis,
            )
        object.__setattr__(self, "hysteresis", h)

    def check(self, dt: float, mass: float, damping: float, stiffness: float) -> None:
        """Check that the explicit-Euler reference integration stays stable at ``dt`` [s].

        Args:
            dt: sample time [s].
            mass, damping, stiffness: the tangential impedance (m, d, k) the end acts on.

        Raises:
            ConfigurationError: λ_e·dt > 0.5 (stop), or the end spring too stiff for its
                damping at this dt: explicit Euler needs dt·(k + k_e) < (d + d_e)/2 for
                margin (a damped oscillator is stable for ω dt < 2ζ, i.e. dt k < d).
        """
        if self.mode == "stop" and self.rate * dt > 0.5:
            raise ConfigurationError(
                f"ends.rate = {self.rate:g} 1/s is too fast for dt = {dt:g} s (rate·dt must be "
                f"<= 0.5); use rate <= {0.5 / dt:g} 1/s",
                name="ends.rate",
                value=self.rate,
            )
        if self.mode == "spring":
            k = stiffness + self.stiffness
            d = damping + self.damping
            if dt * k >= 0.5 * d:
                raise ConfigurationError(
                    f"end spring k_e = {self.stiffness:g} N/m, d_e = {self.damping:g} N s/m "
                    f"with the tangential impedance (m {mass:g} kg, d {damping:g} N s/m) is "
                    f"unstable in the explicit reference integration at dt = {dt:g} s: need "
                    f"dt·(k + k_e) < (d + d_e)/2; lower the stiffness below "
                    f"{0.5 * d / dt - stiffness:g} N/m or raise the damping",
                    name="ends.stiffness",
                    value=self.stiffness,
                )


@dataclass(frozen=True)
class PullIn:
    """Rate-limited pull-in of a hard fixture that starts off its manifold (module docstring).

    Attributes:
        speed: largest transversal reference speed [m/s] toward the manifold.
        rate: λ_p [1/s]: below the speed limit the offset decays as e^(−λ_p t).
        acceleration: largest change of that speed [m/s²].
        tolerance: offsets below this [m] are corrected by the position loop directly.
        warn: offsets above this [m] are logged as a warning (how far off it started).
    """

    speed: float = 0.05
    rate: float = 10.0
    acceleration: float = 0.25
    tolerance: float = 1e-4
    warn: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("speed", "rate", "acceleration", "tolerance", "warn"):
            object.__setattr__(self, name, as_positive(getattr(self, name), f"pull_in.{name}"))


def as_ends(value: Any) -> Ends | None:
    """``None`` (no boundary law), a mode string, a mapping of :class:`Ends` fields, or Ends."""
    if value is None or isinstance(value, Ends):
        return value
    if isinstance(value, str):
        return Ends(mode=value)
    if isinstance(value, dict):
        try:
            return Ends(**value)
        except TypeError as exc:
            raise ConfigurationError(
                f"ends: {exc}; fields are mode, rate, max_deceleration, return_speed, "
                "stiffness, damping, hysteresis",
                name="ends",
                value=value,
            ) from exc
    raise ConfigurationError(
        f"ends must be one of {END_MODES}, an Ends or a mapping of its fields, got {value!r}",
        name="ends",
        value=value,
    )


def as_pull_in(value: Any) -> PullIn | None:
    """``None`` / False (no pull-in), True (defaults), a mapping of fields, or a PullIn."""
    if value is None or value is False:
        return None
    if value is True:
        return PullIn()
    if isinstance(value, PullIn):
        return value
    if isinstance(value, dict):
        try:
            return PullIn(**value)
        except TypeError as exc:
            raise ConfigurationError(
                f"pull_in: {exc}; fields are speed, rate, acceleration, tolerance, warn",
                name="pull_in",
                value=value,
            ) from exc
    raise ConfigurationError(
        f"pull_in must be None, True, a PullIn or a mapping of its fields, got {value!r}",
        name="pull_in",
        value=value,
    )
