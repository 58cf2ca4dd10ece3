"""The files of a run: ``log.npz``, ``metrics.json`` and the figures, in one directory."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vfix.report import metrics as _metrics

__all__ = [
    "write_outputs",
]


# ========================================================================== outputs
def write_outputs(
    built: Any, log: Any, metrics: dict[str, Any], out_dir: str | Path, figures: bool = True
) -> list[Path]:
    """Write ``out_dir/log.npz``, ``out_dir/metrics.json`` and (optionally) the figures.

    ``metrics.json`` is written before the figures (so it survives a plotting error) and again
    afterwards with the list of figure files (``metrics["figures"]``, names relative to
    ``out_dir``).

    Args:
        built: the BuiltScenario of the run.
        log: its SimLog.
        metrics: the dict of :func:`summarize` (plus anything the caller added).
        out_dir: output directory (created).
        figures: also write the PNG/PDF figures (:func:`vfix.report.figures.write_figures`).

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [Path(log.save(out / "log.npz"))]
    mpath = _metrics.write_metrics_json(out / "metrics.json", metrics)
    written.append(mpath)
    if figures:
        from vfix.report.figures import write_figures

        files = write_figures(built, log, out)
        written.extend(files)
        metrics["figures"] = [str(Path(f).relative_to(out)) for f in files]
        _metrics.write_metrics_json(mpath, metrics)
    return written
