"""The persistent reference state of a manifold controller (explicit, inspectable, settable)."""

from __future__ import annotations

import numpy as np

from vfix.control.workspace import REFERENCE_STATE
from vfix.errors import ConfigurationError

__all__ = ["ReferenceState"]


class ReferenceState:
    """The persistent reference state of a manifold controller (explicit, inspectable, settable).

    All attributes are *views* into one (6, 6) buffer the kernel updates in place; rows 0..k−1
    are tangential (η), rows k..2 transversal (ξ), rows 3..5 rotational (geometric laws:
    φ_pd of (25); analytic-Jacobian laws: the Euler reference y_r^p). Values are the references
    for the *next* sample (see the module docstring for the Euler ordering).

    Args:
        k: number of tangential coordinates.
        buffer: the (6, 6) float64 array to use as :attr:`buffer` (a controller passes a view
            of its workspace; it is zeroed), or None for a new one.

    Attributes:
        buffer: (6, 6) rows ``x^p, ẋ^p, x^d, ẋ^d, ẍ^d, ∫e``.
        rows: the same rows by name (``rows["x_p"]`` …, fields of
            :data:`vfix.control.workspace.REFERENCE_STATE`), views of :attr:`buffer`.
        k: number of tangential coordinates (2 surface, 1 path).
    """

    def __init__(self, k: int, buffer: np.ndarray | None = None) -> None:
        self.k = int(k)
        if buffer is None:
            buffer = np.zeros((6, 6))
        elif (
            buffer.shape != (6, 6) or buffer.dtype != np.float64 or not buffer.flags["C_CONTIGUOUS"]
        ):
            raise ConfigurationError(
                "buffer must be a C-contiguous (6, 6) float64 array, got "
                f"{buffer.dtype} {buffer.shape}",
                name="buffer",
            )
        else:
            buffer[:] = 0.0
        self.buffer = buffer
        # the rows by name (a view of buffer: REFERENCE_STATE is six (6,) float64 fields)
        self.rows = buffer.reshape(-1).view(REFERENCE_STATE)[0]

    # tangential
    @property
    def eta_ref(self) -> np.ndarray:
        """η^p, (k,) [m]."""
        return self.rows["x_p"][: self.k]

    @property
    def eta_dot_ref(self) -> np.ndarray:
        """η̇^p, (k,) [m/s]."""
        return self.rows["v_p"][: self.k]

    @property
    def eta_desired(self) -> np.ndarray:
        """η^d, (k,) [m] (the tangential spring's anchor)."""
        return self.rows["x_d"][: self.k]

    # transversal
    @property
    def xi_ref(self) -> np.ndarray:
        """ξ^p, (3 − k,) [m]."""
        return self.rows["x_p"][self.k : 3]

    @property
    def xi_dot_ref(self) -> np.ndarray:
        """ξ̇^p, (3 − k,) [m/s]."""
        return self.rows["v_p"][self.k : 3]

    @property
    def xi_desired(self) -> np.ndarray:
        """ξ^d (soft) or the hard reference Δσ(t), (3 − k,) [m]."""
        return self.rows["x_d"][self.k : 3]

    # rotational
    @property
    def phi_pd(self) -> np.ndarray:
        """φ_pd of (25) [rad] (analytic-Jacobian laws: y_r^p)."""
        return self.rows["x_p"][3:]

    @property
    def phi_pd_dot(self) -> np.ndarray:
        """φ̇_pd [rad/s]."""
        return self.rows["v_p"][3:]

    @property
    def error_integral(self) -> np.ndarray:
        """∫e of the dynamic position law, (6,) [m s]."""
        return self.rows["z"]

    def copy(self) -> ReferenceState:
        """A detached copy (for logging or a later :meth:`ManifoldController.restore`)."""
        out = ReferenceState(self.k)
        out.buffer[:] = self.buffer
        return out

    def __repr__(self) -> str:
        return (
            f"ReferenceState(eta_ref={self.eta_ref.tolist()}, "
            f"eta_dot_ref={self.eta_dot_ref.tolist()}, xi_ref={self.xi_ref.tolist()}, "
            f"phi_pd={self.phi_pd.tolist()})"
        )
