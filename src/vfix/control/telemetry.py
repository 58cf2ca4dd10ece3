"""Telemetry rows of the controllers: spec, size, offsets, and the compiled gather.

A controller's :meth:`telemetry` is a dict of named signals; :meth:`telemetry_spec` is its
layout ``(key, shape, kind)`` and :meth:`telemetry_into` writes the same values into one flat
float64 row (a log line). On the hot path that row is gathered from the controller's
workspace with one precomputed index table (:func:`workspace_index_table`, :func:`nb_gather`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from vfix.errors import ConfigurationError

TelemetrySpec = tuple[tuple[str, tuple[int, ...], str], ...]


@njit(cache=True)
def nb_gather(src: np.ndarray, idx: np.ndarray, out: np.ndarray) -> bool:
    """``out[i] = src[idx[i]]`` (telemetry rows); False (nothing written) if the sizes differ."""
    n = idx.shape[0]
    if out.shape[0] != n:
        return False
    for i in range(n):
        out[i] = src[idx[i]]
    return True


def ws_index(ws: np.ndarray, view: np.ndarray) -> np.ndarray:
    """Flat indices (C order) into ``ws`` (1-D float64) of the elements of ``view`` of it."""
    if not np.shares_memory(ws, view):
        raise ValueError("view is not a view of the workspace")
    off = view.__array_interface__["data"][0] - ws.__array_interface__["data"][0]
    base = np.arange(ws.size, dtype=np.int64)
    idx = np.lib.stride_tricks.as_strided(base[off // 8 :], shape=view.shape, strides=view.strides)
    return np.ascontiguousarray(idx).ravel()


def telemetry_spec_of(tel: dict[str, Any]) -> tuple[tuple[str, tuple[int, ...], str], ...]:
    """``(key, shape, kind)`` of a telemetry dict (kind 'b' bool, 'i' int, 'f' float)."""
    spec = []
    for key, val in tel.items():
        if isinstance(val, bool | np.bool_):
            kind = "b"
        elif isinstance(val, int | np.integer):
            kind = "i"
        else:
            arr = np.asarray(val)
            kind = "b" if arr.dtype == bool else "i" if arr.dtype.kind in "iu" else "f"
        spec.append((key, tuple(int(n) for n in np.shape(val)), kind))
    return tuple(spec)


def telemetry_spec_of_dtype(dtype: np.dtype) -> TelemetrySpec:
    """``(key, shape, kind)`` per field of a telemetry row's dtype, in its order: the names and
    shapes of the fields; kind ``'b'`` for a bool field, ``'i'`` for an integer field, ``'f'``
    otherwise (the row itself stores every value as float64)."""
    spec = []
    for name in dtype.names or ():
        sub = dtype.fields[name][0]
        kind = sub.base.kind
        spec.append(
            (
                name,
                tuple(int(n) for n in sub.shape),
                "b" if kind == "b" else "i" if kind in "iu" else "f",
            )
        )
    return tuple(spec)


def telemetry_size(spec: tuple[tuple[str, tuple[int, ...], str], ...]) -> int:
    """N = Σ prod(shape): the length of a telemetry row of ``spec``."""
    return sum(math.prod(shape) for _key, shape, _kind in spec)


def telemetry_offsets(
    spec: tuple[tuple[str, tuple[int, ...], str], ...],
) -> dict[str, tuple[int, int]]:
    """``{key: (offset, size)}`` of each key's values in a telemetry row of ``spec``."""
    offs: dict[str, tuple[int, int]] = {}
    i = 0
    for key, shape, _kind in spec:
        n = math.prod(shape)
        offs[key] = (i, n)
        i += n
    return offs


def fill_telemetry_row(
    tel: dict[str, Any], spec: tuple[tuple[str, tuple[int, ...], str], ...], out: Any
) -> None:
    """The general ``telemetry_into``: ``tel`` (a telemetry dict of ``spec``) into ``out``."""
    n = telemetry_size(spec)
    if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (n,)):
        raise ConfigurationError(
            f"out must be a float64 array of shape ({n},), got "
            f"{getattr(out, 'dtype', type(out).__name__)} {np.shape(out)}",
            name="out",
        )
    i = 0
    for key, shape, _kind in spec:
        size = math.prod(shape)
        val = np.asarray(tel[key], dtype=np.float64)
        if val.shape != shape:
            raise ConfigurationError(
                f"telemetry key {key!r} has shape {val.shape}, the spec {shape} (the spec "
                "is fixed from reset to reset)",
                name=key,
            )
        out[i : i + size] = val.ravel()
        i += size


def workspace_index_table(
    ws: np.ndarray,
    items: list[tuple[str, Any]],
    spec: tuple[tuple[str, tuple[int, ...], str], ...],
    zero: int,
    one: int,
) -> np.ndarray:
    """Gather indices into ``ws`` for telemetry ``items`` (views of ``ws``; ints/bools 0 or 1
    map to the slots ``zero``/``one`` holding those constants), checked against ``spec``."""
    if [key for key, _v in items] != [key for key, _s, _k in spec]:
        raise RuntimeError("telemetry items and spec disagree (keys)")  # a bug, not misuse
    parts = []
    for (key, val), (_k, shape, _kind) in zip(items, spec, strict=True):
        if isinstance(val, np.ndarray):
            if val.shape != shape:
                raise RuntimeError(f"telemetry item {key!r}: shape {val.shape} != {shape}")
            parts.append(ws_index(ws, val))
        else:
            if val not in (0, 1) or shape != ():
                raise RuntimeError(f"telemetry item {key!r}: no constant slot for {val!r}")
            parts.append(np.array([one if val else zero], dtype=np.int64))
    return np.concatenate(parts)
