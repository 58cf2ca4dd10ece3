"""Run reports: plant-truth metrics and series, the paper's targets, run summaries
(metrics.json), the files of a run, figures equivalent to the paper's Figs. 6–15, and the
reproduction report (docs/reproduction.md).

Reads the logs it is given: imports nothing of the simulator, the scenarios or the command line
(docs/architecture.md)."""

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
        # series from plant truth
        "ManifoldSeries": ".series",
        "manifold_series": ".series",
        # the paper's targets
        "EXPERIMENTS": ".targets",
        "target_entry": ".targets",
        # run summaries and the files of a run
        "summarize": ".summary",
        "write_outputs": ".outputs",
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
