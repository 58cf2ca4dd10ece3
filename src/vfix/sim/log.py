"""Simulation logs: per-sample arrays of one run, saved as ``log.npz`` (docs/log-format.md).

Row k of every array belongs to the sample at t_k = k · dt: the plant state at t_k, the
measurement and command computed at t_k, the operator wrench applied from t_k on, and the joint
torque applied over [t_k, t_k + dt). Controller telemetry keys are stored with the prefix
``tm_`` in the file and without it in :attr:`SimLog.telemetry`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["CORE_KEYS", "JOINT_KEYS", "TELEMETRY_PREFIX", "SimLog", "core_shapes", "load_log"]

TELEMETRY_PREFIX = "tm_"

WRENCH = 6
"""Entries of a wrench [f; m] (task space: the same for any arm)."""

JOINT_KEYS = ("q", "dq", "command", "tau")
"""Core keys with one column per joint (n columns for an n-joint arm)."""


def core_shapes(n_joints: int) -> dict[str, tuple[int, ...]]:
    """Per-row shapes of the core arrays of a log of an arm with ``n_joints`` joints.

    Joint keys (:data:`JOINT_KEYS`) have n columns; the TCP and wrench keys have their
    task-space sizes (3, (3, 3), :data:`WRENCH`) whatever n; ``t`` and ``mode`` are scalars.
    """
    nj = (int(n_joints),)
    return {
        "t": (),
        "q": nj,
        "dq": nj,
        "p_tcp": (3,),
        "R_tcp": (3, 3),
        "v_tcp": (3,),
        "omega_tcp": (3,),
        "wrench_true": (WRENCH,),
        "wrench_meas": (WRENCH,),
        "wrench_sensor": (WRENCH,),
        "command": nj,
        "tau": nj,
        "mode": (),
    }


CORE_KEYS: dict[str, tuple[int, ...]] = core_shapes(6)
"""Per-sample arrays every log holds, with their per-row shape for a 6-joint arm (the built-in
``vfix6``); a log of an n-joint arm has :func:`core_shapes` (n) (the joint count is read from
``q``)."""


@dataclass
class SimLog:
    """The record of one simulation run (plant truth, measurements, commands, telemetry).

    Attributes:
        t: (N,) [s].
        q, dq: (N, n) joint positions [rad] and velocities [rad/s] (n joints, n >= 1).
        p_tcp: (N, 3) true TCP position [m], world.
        R_tcp: (N, 3, 3) true TCP orientation (tool-to-world).
        v_tcp, omega_tcp: (N, 3) true TCP linear [m/s] / angular [rad/s] velocity, world axes.
        wrench_true: (N, 6) operator wrench [N, Nm], world axes about the TCP (applied).
        wrench_meas: (N, 6) measured wrench as given to the controller (world axes about the
            TCP, from the sensor via ``Robot.wrench_sensor_to_world_tcp``).
        wrench_sensor: (N, 6) raw sensor reading [N, Nm], sensor axes.
        command: (N, n) controller output (τ_d [Nm] or q̇_ref [rad/s]).
        tau: (N, n) applied joint torque [Nm] over [t_k, t_k + dt).
        mode: (N,) int, controller mode (telemetry ``'mode'``, 0 if absent).
        mode_names: names of the modes (index = mode value), may be empty.
        telemetry: other controller telemetry, key -> (N, ...) array.
        meta: JSON-serializable metadata (dt, command mode, plant info, ...).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    p_tcp: np.ndarray
    R_tcp: np.ndarray
    v_tcp: np.ndarray
    omega_tcp: np.ndarray
    wrench_true: np.ndarray
    wrench_meas: np.ndarray
    wrench_sensor: np.ndarray
    command: np.ndarray
    tau: np.ndarray
    mode: np.ndarray
    mode_names: list[str] = field(default_factory=list)
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = None
        q = np.asarray(self.q)
        if q.ndim != 2 or q.shape[1] < 1:
            raise ConfigurationError(
                f"log key 'q' must have shape (N, n) with n >= 1 joints, got {q.shape}",
                name="q",
                value=q.shape,
            )
        nj = q.shape[1]  # the arm's joint count: q, dq, command and tau columns
        for key, shape in core_shapes(nj).items():
            arr = np.asarray(getattr(self, key))
            if n is None:
                n = arr.shape[0] if arr.ndim else 0
            if arr.shape != (n, *shape):
                raise ConfigurationError(
                    f"log key {key!r} must have shape {(n, *shape)}, got {arr.shape}",
                    name=key,
                    value=arr.shape,
                )
        for key, arr in self.telemetry.items():
            a = np.asarray(arr)
            if a.ndim == 0 or a.shape[0] != n:
                raise ConfigurationError(
                    f"telemetry {key!r} must have {n} rows, got shape {a.shape}",
                    name=key,
                    value=a.shape,
                )
        self.mode_names = [str(s) for s in self.mode_names]

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Sample period [s] (from ``meta['dt']``, else from t)."""
        if "dt" in self.meta:
            return float(self.meta["dt"])
        return float(self.t[1] - self.t[0]) if len(self) > 1 else float("nan")

    @property
    def duration(self) -> float:
        """Covered time N · dt [s]."""
        return len(self) * self.dt

    def get(self, key: str, default: Any = None) -> Any:
        """A core array, or a telemetry array by name (with or without ``tm_``)."""
        if key in CORE_KEYS:
            return getattr(self, key)
        name = key[len(TELEMETRY_PREFIX) :] if key.startswith(TELEMETRY_PREFIX) else key
        return self.telemetry.get(name, default)

    def __getitem__(self, key: str) -> np.ndarray:
        value = self.get(key)
        if value is None:
            raise KeyError(key)
        return value

    def truncated(self, n: int) -> SimLog:
        """A copy holding the first n samples."""
        kw = {k: np.array(getattr(self, k)[:n]) for k in CORE_KEYS}
        tel = {k: np.array(v[:n]) for k, v in self.telemetry.items()}
        return SimLog(**kw, mode_names=list(self.mode_names), telemetry=tel, meta=dict(self.meta))

    @classmethod
    def concatenate(cls, logs: Sequence[SimLog], meta: Mapping[str, Any] | None = None) -> SimLog:
        """One log of consecutive runs (e.g. the chunks of a live loop, ``run(reset=False)``).

        Args:
            logs: at least one log; all must have the same telemetry keys and per-row shapes.
            meta: the joined log's metadata (default: the first log's, with ``samples``
                updated).

        Raises:
            ConfigurationError: no logs, or logs with different telemetry keys.
        """
        if not logs:
            raise ConfigurationError("concatenate needs at least one log", name="logs", value=0)
        keys = set(logs[0].telemetry)
        for i, log in enumerate(logs):
            if set(log.telemetry) != keys:
                raise ConfigurationError(
                    f"log {i} has telemetry keys {sorted(log.telemetry)}, expected "
                    f"{sorted(keys)} (all logs must come from the same controller)",
                    name="logs",
                    value=i,
                )
        kw = {k: np.concatenate([getattr(log, k) for log in logs]) for k in CORE_KEYS}
        tel = {k: np.concatenate([log.telemetry[k] for log in logs]) for k in logs[0].telemetry}
        joined = dict(logs[0].meta) if meta is None else dict(meta)
        joined["samples"] = int(kw["t"].shape[0])
        return cls(**kw, mode_names=list(logs[0].mode_names), telemetry=tel, meta=joined)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """All arrays as saved: core keys, ``mode_names``, ``tm_<key>``, ``meta_json``."""
        out: dict[str, np.ndarray] = {k: np.asarray(getattr(self, k)) for k in CORE_KEYS}
        out["mode_names"] = np.array(self.mode_names, dtype=np.str_)
        for key, arr in self.telemetry.items():
            out[TELEMETRY_PREFIX + key] = np.asarray(arr)
        out["meta_json"] = np.array(json.dumps(self.meta, default=_json_default, sort_keys=True))
        return out

    def save(self, path: str | Path, *, compress: bool = False) -> Path:
        """Write the log as ``.npz``.

        Args:
            path: a file name ending in ``.npz``, or a directory (``<dir>/log.npz``; created).
            compress: zip-compress the arrays (smaller, slower).

        Returns:
            The path written.
        """
        p = Path(path)
        if p.suffix != ".npz":
            p.mkdir(parents=True, exist_ok=True)
            p = p / "log.npz"
        else:
            p.parent.mkdir(parents=True, exist_ok=True)
        saver = np.savez_compressed if compress else np.savez
        with p.open("wb") as fh:
            saver(fh, **self.to_arrays())
        return p

    @classmethod
    def load(cls, path: str | Path) -> SimLog:
        """Read a log written by :meth:`save` (a ``.npz`` file or a directory holding one)."""
        p = Path(path)
        if p.is_dir():
            p = p / "log.npz"
        if not p.is_file():
            raise ConfigurationError(f"no log file at {p}", name="path", value=str(path))
        with np.load(p, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        return cls.from_arrays(arrays, source=str(p))

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], source: str = "<arrays>") -> SimLog:
        """Build a log from the key -> array mapping of :meth:`to_arrays`."""
        missing = [k for k in CORE_KEYS if k not in arrays]
        if missing:
            raise ConfigurationError(
                f"{source}: log is missing keys {missing}", name="arrays", value=missing
            )
        kw = {k: np.asarray(arrays[k]) for k in CORE_KEYS}
        names = [str(s) for s in np.asarray(arrays.get("mode_names", np.array([], np.str_)))]
        tel = {
            k[len(TELEMETRY_PREFIX) :]: np.asarray(v)
            for k, v in arrays.items()
            if k.startswith(TELEMETRY_PREFIX)
        }
        meta: dict[str, Any] = {}
        if "meta_json" in arrays:
            meta = json.loads(str(np.asarray(arrays["meta_json"])))
        return cls(**kw, mode_names=names, telemetry=tel, meta=meta)


def load_log(path: str | Path) -> SimLog:
    """Read a ``log.npz`` (see :meth:`SimLog.load`)."""
    return SimLog.load(path)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float | int | str | bool) or obj is None:
        return obj
    return repr(obj)
