"""Figures of a run, equivalent to the paper's Figs. 6–15 (matplotlib, no display).

Guidance runs (sec4, ex1, ex2, ex3 and any guidance scenario) get two figures:

* a 3-D view of the manifold (surface mesh or curve) with the plant's TCP trace (Figs. 6, 8,
  10); for Example 3 the xy-plane view of Fig. 12 with the circles of minimum and maximum radius;
* a six-panel figure (Figs. 7, 9, 11, 13): (a) tangential states η vs η^p [m], (b) transversal
  ξ (plant truth) vs ξ^p [mm], (c) true operator forces in manifold coordinates τ [N], (d)
  orientation deviations φ_ed (plant truth) vs φ_pd [deg], (e) true operator torques in the
  σ_r frame μ = R_dᵀ m_op [Nm], (f) first three joint torques [Nm].

Forbidden-region runs (ex4, Figs. 14, 15): a 3-D view of the region's patches (masked to the
feasible boundary) with the trace and the path segments A–G marked; the state-machine mode and
the plant's signed distance to the region over time with the segments shaded; and the panels
of path segment D (tangential, transversal, forces, joint torques).

Figures are :class:`matplotlib.figure.Figure` objects built without pyplot (no GUI backend, no
global state); :func:`save_figures` writes PNG (150 dpi) and PDF. Long logs are decimated to at
most :data:`MAX_POINTS` samples for plotting.

The guidance figures are drawn in :mod:`vfix.report.guidance_plots`, the forbidden-region ones
in :mod:`vfix.report.region_plots`, on the shared helpers of :mod:`vfix.report.plotting`; this
module picks them for a run and writes the files.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vfix.errors import ConfigurationError
from vfix.report.guidance_plots import guidance_figures
from vfix.report.plotting import FIGURE_NUMBERS, MAX_POINTS, _as2d, _stride
from vfix.report.region_plots import region_figures
from vfix.report.series import (
    deviation_series,
    parse_segments,
)

__all__ = [
    "FIGURE_NUMBERS",
    "MAX_POINTS",
    "build_figures",
    "guidance_figures",
    "region_figures",
    "save_figures",
    "write_figures",
]

logger = logging.getLogger(__name__)


# ==================================================================== dispatch and save
def _radius_band(built: Any, log: Any) -> tuple[float, float] | None:
    circle = built.manifolds[0]
    if not hasattr(circle, "radius"):
        return None
    dev = None
    for owner in (getattr(built, "controller", None), getattr(built, "fixture", None)):
        cand = getattr(owner, "deviation", None)
        if cand is not None and callable(cand):
            dev = cand
            break
    r = float(circle.radius)
    amp = getattr(dev, "amplitude", None)
    if amp is not None:  # a sinusoid: the full band, even if the log is shorter than a period
        a = abs(float(np.atleast_1d(amp)[0]))
        off = float(np.atleast_1d(getattr(dev, "offset", 0.0))[0])
        return r + off - a, r + off + a
    t = np.asarray(log.t, dtype=np.float64)
    values = deviation_series(dev, t[:: _stride(t.size)]) if dev is not None else None
    if values is None:
        ref = _as2d(log.get("xi_ref"))
        values = None if ref is None else ref[np.isfinite(ref[:, 0])]
    if values is None or values.size == 0:
        return None
    return r + float(np.min(values[:, 0])), r + float(np.max(values[:, 0]))


def build_figures(built: Any, log: Any) -> dict[str, Figure]:
    """All figures of a run (guidance or forbidden region), keyed by file stem.

    Args:
        built: the :class:`~vfix.scenarios.scenario.BuiltScenario` (uses ``scenario``,
            ``manifolds``, ``region``, ``controller``, ``analysis``).
        log: the run's SimLog.
    """
    sc = built.scenario
    data = getattr(sc, "data", {}) or {}
    experiment = data.get("experiment")
    title = str(getattr(sc, "title", ""))
    region = getattr(built, "region", None)
    if region is not None:
        segs = parse_segments(dict(getattr(built, "analysis", {}) or {}))
        return region_figures(log, region, segments=segs, experiment=experiment, title=title)
    if not built.manifolds:
        return {}
    ctrl = getattr(built, "controller", None)
    band = _radius_band(built, log) if experiment == "ex3" else None
    return guidance_figures(
        log,
        built.manifolds[0],
        experiment=experiment,
        euler_reference_absolute=bool(getattr(ctrl, "euler_mode", False)),
        radius_band=band,
        title=title,
    )


def save_figures(
    figures: dict[str, Figure],
    out_dir: str | Path,
    *,
    dpi: int = 150,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Write every figure as ``out_dir/<name>.<format>``. Returns the written paths."""
    for fmt in formats:
        if fmt not in ("png", "pdf", "svg"):
            raise ConfigurationError(
                f"formats must be among 'png', 'pdf', 'svg', got {fmt!r}", name="formats", value=fmt
            )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures.items():
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            fig.savefig(path, dpi=dpi)
            written.append(path)
    logger.debug("wrote %d figure files to %s", len(written), out)
    return written


def write_figures(built: Any, log: Any, out_dir: str | Path) -> list[Path]:
    """:func:`build_figures` then :func:`save_figures` (PNG 150 dpi + PDF). Returns the paths."""
    return save_figures(build_figures(built, log), out_dir)
