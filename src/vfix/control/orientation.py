"""Orientation laws without representation singularities (24)–(27) and (32)–(33).

Frames (world = inertial): R_e the tool, R_d = R(σ_r(θ*)) the desired orientation, R_p the
compliant frame. Relative rotations are ``R_p^d = R_dᵀ R_p`` (24), ``R_e^d = R_dᵀ R_e``,
``R_e^p = R_pᵀ R_e``, with ZYX angles φ_pd, φ_ed, φ_ep. Angular velocities are world-frame.

Kinematic identities used (App. B, (46)–(47)): for ``R_b = R_a R(φ)``,
``ω_b = ω_a + R_a T(φ) φ̇``. Hence ``ω_p = ω_d + R_d T(φ_pd) φ̇_pd`` and
``ω_e = ω_d + B_d φ̇_ed`` with ``B_d = R_d T(φ_ed)``, ``Ḃ_d φ̇_ed = ω_d × (ω_e − ω_d) +
R_d Ṫ(φ_ed, φ̇_ed) φ̇_ed``.

* Dynamic law (26) with ω̇_e = v_o gives (27): ``ë + a_o2 ė + a_o1 e = 0``, ``e = φ_ed − φ_pd``.
* Kinematic law (32) with ω_e = v_o gives (33): ``φ̇_ep + a_r φ_ep = 0``.

Only T⁻¹ of the *relative* angle φ_ed is needed (singular at |ϑ_ed| = π/2); the absolute tool
angles never enter, so the laws stay regular when the tool's ZYX ϑ passes ±90°.

The numerics are the numba kernels of :mod:`vfix.control.controller` (``nb_*``); the functions
here validate their inputs and are meant for analysis and tests, not the 1 kHz loop.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from vfix._validate import as_array, as_positive, as_vector
from vfix.control.gains import ImpedanceParams
from vfix.control.law_kernels import (
    nb_dynamic_orientation_input,
    nb_kinematic_orientation_input,
)
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.primitives import (
    nb_euler_from_matrix,
    nb_matrix_from_euler,
    nb_T,
    nb_T_inv,
    nb_wrap,
)

__all__ = [
    "CompliantOrientation",
    "compliance_torque",
    "compliant_frame",
    "dynamic_orientation_input",
    "euler_difference",
    "kinematic_orientation_input",
    "orientation_error",
    "relative_euler_rates",
]

logger = logging.getLogger(__name__)


def _rot(R: Any, name: str) -> np.ndarray:
    return as_array(R, name, (3, 3))


def orientation_error(R_ref: Any, R: Any) -> np.ndarray:
    """ZYX angles [rad] of ``R_refᵀ R`` (e.g. φ_ed with R_ref = R_d, R = R_e). Returns (3,)."""
    return nb_euler_from_matrix(_rot(R_ref, "R_ref").T @ _rot(R, "R"))


def relative_euler_rates(R_ref: Any, phi_rel: Any, omega: Any, omega_ref: Any) -> np.ndarray:
    """φ̇_rel = T⁻¹(φ_rel) R_refᵀ (ω − ω_ref) [rad/s], (3,); world-frame ω in [rad/s].

    Raises:
        SingularityError: |cos ϑ_rel| < 1e-6.
    """
    phi = as_vector(phi_rel, "phi_rel", 3)
    Ti = np.empty((3, 3))
    if not nb_T_inv(phi, Ti):
        raise SingularityError(
            f"relative ZYX angle theta = {float(phi[1])!r} rad is at ±pi/2", value=float(phi[1])
        )
    dw = as_vector(omega, "omega", 3) - as_vector(omega_ref, "omega_ref", 3)
    return Ti @ (_rot(R_ref, "R_ref").T @ dw)


def compliant_frame(
    R_d: Any, omega_d: Any, phi_pd: Any, phi_pd_dot: Any
) -> tuple[np.ndarray, np.ndarray]:
    """R_p = R_d R(φ_pd) (24) and ω_p = ω_d + R_d T(φ_pd) φ̇_pd (Sec. II-B).

    Returns:
        ``(R_p (3, 3), ω_p (3,) [rad/s])``.
    """
    R_d = _rot(R_d, "R_d")
    phi = as_vector(phi_pd, "phi_pd", 3)
    R_p = R_d @ nb_matrix_from_euler(phi)
    omega_p = as_vector(omega_d, "omega_d", 3) + R_d @ (
        nb_T(phi) @ as_vector(phi_pd_dot, "phi_pd_dot", 3)
    )
    return R_p, omega_p


def compliance_torque(R_d: Any, phi_pd: Any, m_op: Any) -> np.ndarray:
    """μ^d = Tᵀ(φ_pd) R_dᵀ m_op of (25): the operator torque m_op [N m] (world axes) in the
    ZYX coordinates of R_p^d, power-conjugate to φ̇_pd. Returns (3,) [N m]."""
    phi = as_vector(phi_pd, "phi_pd", 3)
    return nb_T(phi).T @ (_rot(R_d, "R_d").T @ as_vector(m_op, "m_op", 3))


def dynamic_orientation_input(
    R_d: Any,
    omega_d: Any,
    omegadot_d: Any,
    R_e: Any,
    omega_e: Any,
    phi_pd: Any,
    phi_pd_dot: Any,
    phi_pd_ddot: Any,
    a_o1: float,
    a_o2: float,
) -> np.ndarray:
    """Dynamic orientation law (26): the angular-acceleration input v_o (3,) [rad/s²].

    ``v_o = ω̇_d + Ḃ_d φ̇_ed + B_d (φ̈_pd + a_o2 (φ̇_pd − φ̇_ed) + a_o1 (φ_pd − φ_ed))``.

    Args:
        R_d: desired orientation (3, 3); omega_d, omegadot_d: its ω [rad/s], ω̇ [rad/s²].
        R_e: tool orientation (3, 3); omega_e: tool ω [rad/s] (world).
        phi_pd, phi_pd_dot, phi_pd_ddot: compliant-frame angles (25) and rates.
        a_o1: gain [1/s²] > 0; a_o2: gain [1/s] > 0.

    Raises:
        SingularityError: the relative rotation R_dᵀ R_e reaches ZYX ϑ = ±π/2.
    """
    phi_ed = np.empty(3)
    v_o = np.empty(3)
    ok = nb_dynamic_orientation_input(
        _rot(R_d, "R_d"),
        as_vector(omega_d, "omega_d", 3),
        as_vector(omegadot_d, "omegadot_d", 3),
        _rot(R_e, "R_e"),
        as_vector(omega_e, "omega_e", 3),
        as_vector(phi_pd, "phi_pd", 3),
        as_vector(phi_pd_dot, "phi_pd_dot", 3),
        as_vector(phi_pd_ddot, "phi_pd_ddot", 3),
        as_positive(a_o1, "a_o1"),
        as_positive(a_o2, "a_o2"),
        phi_ed,
        v_o,
    )
    if not ok:
        raise SingularityError(
            f"relative rotation R_d^T R_e has ZYX theta = {float(phi_ed[1])!r} rad (±pi/2)",
            value=float(phi_ed[1]),
        )
    return v_o


def kinematic_orientation_input(
    R_d: Any, omega_d: Any, R_e: Any, phi_pd: Any, phi_pd_dot: Any, a_r: float
) -> np.ndarray:
    """Kinematic orientation law (32): the angular-velocity input v_o (3,) [rad/s].

    ``v_o = ω_p − B_p(φ_ep) a_r φ_ep`` with ``B_p = R_p T(φ_ep)``, ``φ_ep = ZYX(R_pᵀ R_e)``.

    Args:
        R_d: desired orientation (3, 3); omega_d: its ω [rad/s].
        R_e: tool orientation (3, 3).
        phi_pd, phi_pd_dot: compliant-frame angles and rates (φ_pd = 0 for a stiff orientation).
        a_r: gain [1/s] > 0.
    """
    phi_ep = np.empty(3)
    v_o = np.empty(3)
    nb_kinematic_orientation_input(
        _rot(R_d, "R_d"),
        as_vector(omega_d, "omega_d", 3),
        _rot(R_e, "R_e"),
        as_vector(phi_pd, "phi_pd", 3),
        as_vector(phi_pd_dot, "phi_pd_dot", 3),
        as_positive(a_r, "a_r"),
        phi_ep,
        v_o,
    )
    return v_o


def euler_difference(a: Any, b: Any) -> np.ndarray:
    """Componentwise ``a − b`` wrapped to [−π, π) [rad] (Euler-angle errors of (19)/(31))."""
    a = as_vector(a, "a", 3)
    b = as_vector(b, "b", 3)
    return np.array([nb_wrap(a[i] - b[i]) for i in range(3)])


class CompliantOrientation:
    """The rotational impedance (25) ``m_r φ̈_pd + d_r φ̇_pd + k_r φ_pd = μ^d`` (explicit Euler).

    Same sample ordering as :class:`vfix.control.impedance.ImpedanceFilter`: :meth:`step` returns
    the (φ_pd, φ̇_pd, φ̈_pd) used at this sample and advances the state.

    Args:
        params: m_r [kg m²], d_r [N m s/rad], k_r [N m/rad] (a nonlinear k is evaluated per
            component at φ_pd).
        dt: sample time > 0 [s].
    """

    def __init__(self, params: ImpedanceParams, dt: float) -> None:
        if not isinstance(params, ImpedanceParams):
            raise ConfigurationError(
                f"params must be an ImpedanceParams, got {params!r}", name="params", value=params
            )
        self.params = params
        self.dt = as_positive(dt, "dt")
        self.phi = np.zeros(3)
        self.phi_dot = np.zeros(3)

    def reset(self, phi: Any = None, phi_dot: Any = None) -> None:
        """Set φ_pd and φ̇_pd (default zeros)."""
        self.phi[:] = 0.0 if phi is None else as_vector(phi, "phi", 3)
        self.phi_dot[:] = 0.0 if phi_dot is None else as_vector(phi_dot, "phi_dot", 3)

    def step(self, R_d: Any, m_op: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One sample under the operator torque ``m_op`` (3,) [N m], world axes."""
        mu = compliance_torque(R_d, self.phi, m_op)
        p = self.params
        k = np.array([p.stiffness(float(x)) for x in self.phi])
        acc = (mu - p.d * self.phi_dot - k * self.phi) / p.m
        out = (self.phi.copy(), self.phi_dot.copy(), acc)
        self.phi += self.dt * self.phi_dot
        self.phi_dot += self.dt * acc
        return out
