"""Campaign figures: the headline figure's histogram with the bound, the worst trial over time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["display_scale", "histogram", "worst_timeseries"]

_LENGTH_WORDS = ("penetration", "deviation", "distance", "xi", "error")


def display_scale(metric: str | None) -> tuple[float, str]:
    """(factor SI → display, unit) of a headline figure: lengths in mm, else SI as is."""
    name = (metric or "").lower()
    if any(w in name for w in _LENGTH_WORDS) and "orientation" not in name:
        return 1e3, "mm"
    return 1.0, ""


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def histogram(path: Path, values: np.ndarray, summary: dict[str, Any]) -> Path:
    """Histogram of the headline figure over the measured trials, bound and p99 marked.

    Args:
        path: the PNG to write.
        values: (n,) headline figures of the trials with status ok/violation [SI].
        summary: the campaign summary (``metric``, ``bound``, ``p99``, counts).
    """
    plt = _pyplot()
    scale, unit = display_scale(summary.get("metric"))
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    v = np.asarray(values, dtype=float) * scale
    bins = min(50, max(10, v.size // 10))
    pos = v[v > 0.0]
    if pos.size and float(np.max(pos)) > 100.0 * float(np.min(pos)):
        # heavy tails (a breached fixture next to µm-level trials): logarithmic axis, the
        # trials at exactly 0 in the first bin
        lo = float(np.min(pos))
        edges = np.geomspace(lo, float(np.max(pos)) * 1.0001, bins + 1)
        ax.hist(np.maximum(v, lo), bins=edges, color="#4477aa", alpha=0.85)
        ax.set_xscale("log")
    elif v.size:
        ax.hist(v, bins=bins, color="#4477aa", alpha=0.85)
    bound = summary.get("bound")
    if bound is not None:
        ax.axvline(bound * scale, color="#cc3311", lw=2, label=f"bound {bound * scale:.4g} {unit}")
    if summary.get("p99") is not None:
        ax.axvline(summary["p99"] * scale, color="#222222", ls="--", lw=1, label="p99")
    ax.set_xlabel(f"{summary.get('metric')} [{unit or 'SI'}]")
    ax.set_ylabel("trials")
    ax.set_title(
        f"{summary.get('scenario')}: {summary.get('trials')} trials, "
        f"{summary.get('failures', 0)} failed, {summary.get('violations', 0)} over the bound",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def worst_timeseries(path: Path, built: Any, log: Any, summary: dict[str, Any]) -> Path:
    """The worst trial over time: penetration of the forbidden region (or distance from the
    guidance manifold) of the TRUE TCP, with the bound, and the true operator force ‖f‖.

    Args:
        path: the PNG to write.
        built: the trial's BuiltScenario. log: its SimLog.
        summary: the campaign summary (``metric``, ``bound``, ``worst_trial``).
    """
    from vfix.report import summary as rs
    from vfix.report.metrics import transversal_deviation

    plt = _pyplot()
    t = np.asarray(log.t, dtype=float)
    if getattr(built, "region", None) is not None:
        d = rs.region_distances(built.region, log.p_tcp, log.t)
        if hasattr(rs, "region_depths"):  # the depth into the region as a set
            signal = rs.region_depths(built.region, log.p_tcp, log.t, d)
        else:
            signal = np.where(np.isfinite(d), np.maximum(-d, 0.0), 0.0)
        label = "penetration depth"
    else:
        res = transversal_deviation(log, built.manifolds[0], return_series=True)
        t, signal = np.asarray(res["t"]), np.asarray(res["deviation"])
        label = "distance from the manifold"
    scale, unit = display_scale(summary.get("metric") or "distance")
    f = np.linalg.norm(np.asarray(log.wrench_true, dtype=float)[:, :3], axis=1)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 4.8))
    a1.plot(t, signal * scale, color="#4477aa", lw=1)
    if summary.get("bound") is not None:
        a1.axhline(summary["bound"] * scale, color="#cc3311", lw=1.5, label="bound")
        a1.legend(fontsize=8)
    a1.set_ylabel(f"{label}\n[{unit or 'SI'}]", fontsize=8)
    a1.set_title(
        f"worst trial {summary.get('worst_trial')} (seed {summary.get('worst_seed')}): "
        f"{summary.get('metric')} = {(summary.get('worst') or float('nan')) * scale:.4g} {unit}",
        fontsize=9,
    )
    a2.plot(np.asarray(log.t, dtype=float), f, color="#228833", lw=1)
    a2.set_ylabel("operator force ‖f‖ [N]", fontsize=8)
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
