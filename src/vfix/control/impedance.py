"""Reference impedance filters (23)/(42) and impedance identification.

Per coordinate ``m ë^pd + d ė^pd + k(e^pd) e^pd = τ`` with ``e^pd = x^p − x^d``: the reference
``x^p`` of the inner position loop is the output of a virtual mass-spring-damper driven by the
projected operator force τ (22) around the external reference ``x^d`` (Sec. II-A.6).

Integration: explicit Euler at the sample time dt (the paper's choice), in this order at sample
``k``: use ``(x_k, ẋ_k)``, compute ``ẍ_k = ẍ^d + (τ_k − d (ẋ_k − ẋ^d) − k (x_k − x^d)) / m``,
then ``x_{k+1} = x_k + dt ẋ_k`` and ``ẋ_{k+1} = ẋ_k + dt ẍ_k``. :meth:`ImpedanceFilter.step`
returns the sample's ``(x_k, ẋ_k, ẍ_k)`` and leaves ``(x_{k+1}, ẋ_{k+1})`` as state. The
controllers in :mod:`vfix.control.controller` use the same ordering inside their kernel.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from vfix._validate import as_array, as_positive, as_vector
from vfix.control.gains import ImpedanceParams
from vfix.errors import ConfigurationError

__all__ = ["ImpedanceFilter", "ImpedanceSample", "identify_impedance"]

logger = logging.getLogger(__name__)


class ImpedanceSample(NamedTuple):
    """Reference used at one sample: position, velocity, acceleration, each (n,)."""

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray


class ImpedanceFilter:
    """Vector reference impedance (23)/(42), explicit Euler (see the module docstring).

    Args:
        params: one :class:`ImpedanceParams` for all ``n`` rows, or a sequence of ``n``.
        dt: sample time > 0 [s].
        n: number of rows (required when ``params`` is a single ImpedanceParams; default 1).

    Attributes:
        x: reference position for the next sample, (n,).
        v: reference velocity for the next sample, (n,).
    """

    def __init__(
        self, params: ImpedanceParams | Sequence[ImpedanceParams], dt: float, n: int | None = None
    ) -> None:
        if isinstance(params, ImpedanceParams):
            rows = [params] * (1 if n is None else int(n))
        else:
            rows = list(params)
            if n is not None and len(rows) != int(n):
                raise ConfigurationError(
                    f"got {len(rows)} ImpedanceParams for n = {n} rows", name="params", value=n
                )
        if not rows or not all(isinstance(p, ImpedanceParams) for p in rows):
            raise ConfigurationError(
                f"params must be ImpedanceParams (or a non-empty sequence of them), got {params!r}",
                name="params",
                value=params,
            )
        self.params = tuple(rows)
        self.n = len(rows)
        self.dt = as_positive(dt, "dt")
        self._m = np.array([p.m for p in rows])
        self._d = np.array([p.d for p in rows])
        self._k = np.array([p.stiffness(0.0) if not p.nonlinear else 0.0 for p in rows])
        self._nonlinear = [i for i, p in enumerate(rows) if p.nonlinear]
        self.x = np.zeros(self.n)
        self.v = np.zeros(self.n)

    def reset(self, x: Any = None, v: Any = None) -> None:
        """Set the reference state (default zeros): ``x`` (n,) and ``v`` (n,)."""
        self.x[:] = 0.0 if x is None else as_vector(np.reshape(x, -1), "x", self.n)
        self.v[:] = 0.0 if v is None else as_vector(np.reshape(v, -1), "v", self.n)

    def stiffness(self, e: np.ndarray) -> np.ndarray:
        """Row stiffnesses at reference deviations ``e`` (n,)."""
        k = self._k.copy()
        for i in self._nonlinear:
            k[i] = self.params[i].stiffness(float(e[i]))
        return k

    def step(
        self, force: Any, x_d: Any = None, v_d: Any = None, a_d: Any = None
    ) -> ImpedanceSample:
        """Advance one sample under the projected force ``force`` (n,) [N or N m].

        Args:
            force: τ (n,).
            x_d, v_d, a_d: external reference and its derivatives (n,) (default 0).

        Returns:
            The reference ``(x_k, ẋ_k, ẍ_k)`` of this sample.
        """
        n = self.n
        f = as_vector(np.reshape(force, -1), "force", n)
        xd = np.zeros(n) if x_d is None else as_vector(np.reshape(x_d, -1), "x_d", n)
        vd = np.zeros(n) if v_d is None else as_vector(np.reshape(v_d, -1), "v_d", n)
        ad = np.zeros(n) if a_d is None else as_vector(np.reshape(a_d, -1), "a_d", n)
        e = self.x - xd
        a = ad + (f - self._d * (self.v - vd) - self.stiffness(e) * e) / self._m
        out = ImpedanceSample(self.x.copy(), self.v.copy(), a)
        self.x += self.dt * self.v
        self.v += self.dt * a
        return out


def identify_impedance(
    x: Any, v: Any, a: Any, force: Any, *, fit_mass: bool = True, mass: float | None = None
) -> tuple[float, float, float]:
    """Least-squares fit of ``m a + d v + k x = τ`` over logged samples.

    Args:
        x: deviation samples (N,) [m or rad] (e.g. ξ − ξ^d of the actual tool).
        v: their rates (N,).
        a: their accelerations (N,).
        force: the projected force τ (N,).
        fit_mass: fit m too (else ``mass`` must be given and is held fixed).
        mass: the known mass when ``fit_mass`` is False.

    Returns:
        ``(m, d, k)``.
    """
    x = as_array(x, "x", (None,))
    v = as_array(v, "v", (x.shape[0],))
    a = as_array(a, "a", (x.shape[0],))
    f = as_array(force, "force", (x.shape[0],))
    if x.shape[0] < 3:
        raise ConfigurationError(
            f"need at least 3 samples to identify (m, d, k), got {x.shape[0]}", name="x"
        )
    if fit_mass:
        A = np.column_stack([a, v, x])
        sol = np.linalg.lstsq(A, f, rcond=None)[0]
        return float(sol[0]), float(sol[1]), float(sol[2])
    m = as_positive(mass, "mass")
    A = np.column_stack([v, x])
    sol = np.linalg.lstsq(A, f - m * a, rcond=None)[0]
    return m, float(sol[0]), float(sol[1])
