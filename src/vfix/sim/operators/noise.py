"""Seeded (optionally low-passed) random force: hand tremor, a sensor-independent disturbance.

The tremor samples are drawn in blocks of ``NOISE_BLOCK`` (numpy's generator fills a block with
the same stream as per-sample draws, so a seed gives the same sequence) into the generator's named
record (:func:`noise_dtype`), which the compiled kernels consume row by row;
:class:`~vfix.sim.operators.hand.HandOperator` keeps the same record inside its own.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from vfix._validate import as_positive
from vfix.sim.operators.base import Operator, Vec

__all__ = ["NOISE_BLOCK", "TremorNoise", "noise_dtype"]

NOISE_BLOCK = 256
"""Tremor samples drawn per call of the generator (the stream does not depend on it)."""

_F8, _I8 = np.float64, np.int64


@functools.cache
def noise_dtype() -> np.dtype:
    """The tremor generator's state record (one per generator; the kernels read it by name).

    :class:`TremorNoise` keeps it as a (1,) array, :class:`~vfix.sim.operators.hand.HandOperator`
    as the ``noise`` field of its own record.
    """
    return np.dtype(
        [
            ("k", _I8),  # next row of ``block`` to consume (NOISE_BLOCK: used up, refill)
            ("started", _I8),  # 1 once the low-pass holds its first output
            ("a", _F8),  # low-pass pole a = exp(−2π f_c dt) (0: white noise)
            ("c", _F8),  # low-pass input gain (1 − a) g, g = √((1 + a)/(1 − a))
            ("y", _F8, (3,)),  # the last output n_{k−1} [N] (world axes)
            ("block", _F8, (NOISE_BLOCK, 3)),  # raw draws x_k ~ N(0, std²) [N], row by row
        ]
    )


@njit(cache=True, inline="always")
def _noise_draw(nz):
    """Next tremor sample (3 floats) [N] of the noise record ``nz``; advances the filter."""
    k = nz.k
    if k >= NOISE_BLOCK:  # memory safety only: the callers refill when the block is used up
        k = 0
    x0 = nz.block[k, 0]
    x1 = nz.block[k, 1]
    x2 = nz.block[k, 2]
    nz.k = k + 1
    a = nz.a
    if a == 0.0:
        return x0, x1, x2
    y = nz.y
    if nz.started == 0:  # start in the stationary distribution
        nz.started = 1
        y0, y1, y2 = x0, x1, x2
    else:
        c = nz.c
        y0 = a * y[0] + c * x0
        y1 = a * y[1] + c * x1
        y2 = a * y[2] + c * x2
    y[0] = y0
    y[1] = y1
    y[2] = y2
    return y0, y1, y2


@njit(cache=True)
def _noise_into(buf, out):
    """out[0:3] += next tremor sample of the noise record buf[0]; True when the block is used
    up."""
    nz = buf[0]
    n0, n1, n2 = _noise_draw(nz)
    out[0] += n0
    out[1] += n1
    out[2] += n2
    return nz.k >= NOISE_BLOCK


class _Noise:
    """Seeded Gaussian noise, optionally first-order low-passed (tremor-like).

    x_k ~ N(0, std²) per axis; white: n_k = x_k; low-passed: n_0 = x_0 (stationary start),
    n_k = a n_{k−1} + (1 − a) g x_k with a = exp(−2π f_c dt) and g = √((1 + a)/(1 − a)), which
    keeps the stationary std at ``std``. The x_k are drawn ``NOISE_BLOCK`` samples at a time
    into the record ``buf`` (:func:`noise_dtype`, shape (1,), refilled in place); the kernels
    consume them row by row.
    """

    def __init__(
        self,
        std: float,
        cutoff_hz: float | None,
        dt: float,
        seed: int | None,
        buf: np.ndarray | None = None,
    ) -> None:
        self.std = std
        self.seed = seed
        if cutoff_hz is None:
            self._a = 0.0
            self._gain = 1.0
        else:
            a = math.exp(-2.0 * math.pi * cutoff_hz * dt)
            self._a = a
            # stationary std of y_k = a y_{k-1} + (1 - a) g x_k equals std for white x of std
            self._gain = math.sqrt((1.0 + a) / (1.0 - a))
        # the record (1,) may be a view into the owner's kernel record
        self.buf = np.zeros(1, dtype=noise_dtype()) if buf is None else buf
        self._r = self.buf.view(np.recarray)[0]
        self._r.a = self._a
        self._r.c = (1.0 - self._a) * self._gain
        self.reset()

    def reset(self) -> None:
        """Restart the generator from the seed and the filter."""
        self._rng = np.random.default_rng(self.seed)
        self._r.started = 0
        self._r.y[:] = 0.0
        self.refill()

    def refill(self) -> None:
        """Draw the next block of raw samples (in place: the kernels hold ``buf``)."""
        self._r.block[:] = self._rng.normal(0.0, self.std, (NOISE_BLOCK, 3))
        self._r.k = 0

    def sample(self) -> np.ndarray:
        """Next sample (3,) [N]."""
        out = np.zeros(3)
        if _noise_into(self.buf, out):
            self.refill()
        return out


class TremorNoise(Operator):
    """Seeded random force (hand tremor / sensor-independent disturbance), no moment.

    Args:
        std: per-axis std [N] of the force (> 0).
        cutoff_hz: first-order low-pass cutoff [Hz] (None: white); the output std stays
            ``std`` (the input is scaled).
        dt: assumed call period [s] (the control period).
        seed: generator seed.
    """

    def __init__(
        self,
        std: float,
        cutoff_hz: float | None = None,
        dt: float = 1e-3,
        seed: int | None = None,
    ) -> None:
        cutoff = None if cutoff_hz is None else as_positive(cutoff_hz, "cutoff_hz")
        self._noise = _Noise(as_positive(std, "std"), cutoff, as_positive(dt, "dt"), seed)
        self._buf = self._noise.buf

    def reset(self) -> None:
        """Restart the generator (same seed: same sequence)."""
        self._noise.reset()

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc[:3] += the next random force [N] (no moment)."""
        if _noise_into(self._buf, acc):
            self._noise.refill()
