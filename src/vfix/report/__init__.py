"""Run reports: plant-truth metrics, run summaries (metrics.json), figures equivalent to the
paper's Figs. 6–15, and the reproduction report (docs/reproduction.md)."""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        # metrics (plant truth)
        "compute_metrics": ".metrics",
        "penetration": ".metrics",
        "peak_values": ".metrics",
        "tangential_tracking_error": ".metrics",
        "transversal_deviation": ".metrics",
        "write_metrics_json": ".metrics",
        # run summaries
        "EXPERIMENTS": ".summary",
        "ManifoldSeries": ".summary",
        "manifold_series": ".summary",
        "summarize": ".summary",
        "write_outputs": ".summary",
        # figures
        "build_figures": ".figures",
        "guidance_figures": ".figures",
        "region_figures": ".figures",
        "save_figures": ".figures",
        "write_figures": ".figures",
        # reproduction report
        "PAPER_SCENARIOS": ".reproduction",
        "write_report": ".reproduction",
    },
)
