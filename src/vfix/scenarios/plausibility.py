"""Plausibility of a built scenario, checked before the first sample (docs/safety.md).

:func:`check_scenario` runs every check on a :class:`~vfix.scenarios.scenario.BuiltScenario`
and raises :class:`vfix.errors.ScenarioError` naming the file, the key, the value, the limit
and what to do. The checks:

* **resources** (:func:`check_resources`): the log of N = duration/dt samples fits the memory
  budget (:func:`log_budget_bytes`), the MuJoCo timestep dt/substeps is at least
  :data:`MIN_TIMESTEP`, and the estimated wall time is below :data:`MAX_WALL_TIME`.
"""

from __future__ import annotations

import contextlib
import math
import os
from typing import Any

from vfix.errors import ScenarioError

__all__ = [
    "BYTES_PER_SAMPLE",
    "MAX_WALL_TIME",
    "MIN_TIMESTEP",
    "check_resources",
    "check_scenario",
    "log_budget_bytes",
]

BYTES_PER_SAMPLE = 122 * 8
"""Log memory per sample [bytes]: the runner's 62 float64 columns plus ~60 of telemetry."""
MIN_TIMESTEP = 1e-6
"""Smallest MuJoCo timestep dt/substeps [s] accepted (the arm's fastest modes are ~1 ms)."""
MAX_WALL_TIME = 4 * 3600.0
"""Largest estimated wall time [s] of one run (:func:`estimated_wall_time`)."""
_SAMPLE_COST = 60e-6  # [s] controller + runner per sample (measured ~20-40 µs, margin)
_SUBSTEP_COST = 5e-6  # [s] one MuJoCo step of the six-axis arm (~2-3 µs, margin)


def log_budget_bytes() -> int:
    """Largest log a run may allocate [bytes]: 2 GiB, or half the physical memory if less."""
    budget = 2 * 2**30
    with contextlib.suppress(ValueError, OSError, AttributeError):
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        budget = min(budget, phys // 2)
    return budget


def estimated_wall_time(samples: int, substeps: int) -> float:
    """Pessimistic wall time [s] of a run: samples · (60 µs + substeps · 5 µs)."""
    return samples * (_SAMPLE_COST + substeps * _SUBSTEP_COST)


def check_resources(
    duration: Any, dt: float, substeps: int, *, file: str | None, key: str = "duration"
) -> float:
    """Validate ``duration`` [s] against dt, the memory and the time budget; returns it.

    Raises:
        ScenarioError: not a finite number > 0, shorter than dt, a log beyond
            :func:`log_budget_bytes`, a timestep below :data:`MIN_TIMESTEP`, or an estimated
            wall time beyond :data:`MAX_WALL_TIME`.
    """
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise ScenarioError(
            f"must be a number of seconds, got {duration!r}", file=file, key=key, value=duration
        )
    d = float(duration)
    if not (math.isfinite(d) and d > 0.0):
        raise ScenarioError(
            f"must be a finite number of seconds > 0, got {duration!r}",
            file=file,
            key=key,
            value=duration,
        )
    n = round(d / dt)
    if n < 1:
        raise ScenarioError(
            f"= {d:g} s is shorter than one control period dt = {dt:g} s",
            file=file,
            key=key,
            value=duration,
        )
    h = dt / substeps
    if h < MIN_TIMESTEP:
        raise ScenarioError(
            f"= {substeps} gives a MuJoCo timestep dt/substeps = {h:.3g} s below "
            f"{MIN_TIMESTEP:g} s: use fewer substeps (the default 2 resolves the arm)",
            file=file,
            key="plant.substeps",
            value=substeps,
        )
    need = n * BYTES_PER_SAMPLE
    budget = log_budget_bytes()
    if need > budget:
        raise ScenarioError(
            f"= {d:g} s at dt = {dt:g} s is {n} samples, a log of about {need / 2**30:.1f} GiB "
            f"(limit {budget / 2**30:.1f} GiB): shorten it to at most "
            f"{budget / BYTES_PER_SAMPLE * dt:.0f} s or raise dt",
            file=file,
            key=key,
            value=duration,
        )
    wall = estimated_wall_time(n, substeps)
    if wall > MAX_WALL_TIME:
        raise ScenarioError(
            f"= {d:g} s with {substeps} substeps per period would take about {wall / 3600:.1f} h "
            f"(limit {MAX_WALL_TIME / 3600:g} h): shorten the run or use fewer substeps",
            file=file,
            key=key,
            value=duration,
        )
    return d


def check_scenario(built: Any) -> None:
    """Every plausibility check of the module docstring on a built scenario."""
    file = str(built.scenario.file)
    plant = built.plant
    check_resources(built.duration, float(plant.dt), int(plant.config.substeps), file=file)
