"""Seeded (optionally low-passed) random force: hand tremor, a sensor-independent disturbance.

The tremor samples are drawn in blocks of ``NOISE_BLOCK`` (numpy's generator fills a block with
the same stream as per-sample draws, so a seed gives the same sequence) into a float64 buffer
the compiled kernels consume row by row; :class:`~vfix.sim.operators.hand.HandOperator` keeps
the same buffer inside its own kernel buffer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vfix._validate import as_positive
from vfix.sim.operators.base import Operator, Vec

__all__ = ["NOISE_BLOCK", "TremorNoise"]

NOISE_BLOCK = 256
"""Tremor samples drawn per call of the generator (the stream does not depend on it)."""

# noise buffer (offsets from its start): k (next row), a, c = (1 − a)·gain, started, y (3),
# then the block (B, 3)
_N_K, _N_A, _N_C, _N_STARTED, _N_Y, _N_HDR = 0, 1, 2, 3, 4, 8
_N_SIZE = _N_HDR + 3 * NOISE_BLOCK


@njit(cache=True, inline="always")
def _noise_draw(buf, o):
    """Next tremor sample (3 floats) from the noise buffer at offset o; advances the filter."""
    k = int(buf[o + _N_K])
    if k >= NOISE_BLOCK:  # memory safety only: the callers refill when the block is used up
        k = 0
    j = o + _N_HDR + 3 * k
    x0 = buf[j]
    x1 = buf[j + 1]
    x2 = buf[j + 2]
    buf[o + _N_K] = k + 1
    a = buf[o + _N_A]
    if a == 0.0:
        return x0, x1, x2
    y = o + _N_Y
    if buf[o + _N_STARTED] == 0.0:  # start in the stationary distribution
        buf[o + _N_STARTED] = 1.0
        y0, y1, y2 = x0, x1, x2
    else:
        c = buf[o + _N_C]
        y0 = a * buf[y] + c * x0
        y1 = a * buf[y + 1] + c * x1
        y2 = a * buf[y + 2] + c * x2
    buf[y] = y0
    buf[y + 1] = y1
    buf[y + 2] = y2
    return y0, y1, y2


@njit(cache=True)
def _noise_into(buf, out):
    """out[0:3] += next tremor sample; returns True when the block is used up."""
    n0, n1, n2 = _noise_draw(buf, 0)
    out[0] += n0
    out[1] += n1
    out[2] += n2
    return buf[_N_K] >= NOISE_BLOCK


class _Noise:
    """Seeded Gaussian noise, optionally first-order low-passed (tremor-like).

    x_k ~ N(0, std²) per axis; white: n_k = x_k; low-passed: n_0 = x_0 (stationary start),
    n_k = a n_{k−1} + (1 − a) g x_k with a = exp(−2π f_c dt) and g = √((1 + a)/(1 − a)), which
    keeps the stationary std at ``std``. The x_k are drawn ``NOISE_BLOCK`` samples at a time
    into ``buf`` (layout ``_N_*``, refilled in place); the kernels consume them row by row.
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
        # the buffer (_N_SIZE,) may be a view into the owner's kernel buffer
        self.buf = np.zeros(_N_SIZE) if buf is None else buf
        self.buf[_N_A] = self._a
        self.buf[_N_C] = (1.0 - self._a) * self._gain
        self.reset()

    def reset(self) -> None:
        """Restart the generator from the seed and the filter."""
        self._rng = np.random.default_rng(self.seed)
        self.buf[_N_STARTED] = 0.0
        self.buf[_N_Y : _N_Y + 3] = 0.0
        self.refill()

    def refill(self) -> None:
        """Draw the next block of raw samples (in place: the kernels hold ``buf``)."""
        self.buf[_N_HDR:] = self._rng.normal(0.0, self.std, (NOISE_BLOCK, 3)).ravel()
        self.buf[_N_K] = 0.0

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
