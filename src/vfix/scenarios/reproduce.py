"""``vfix report``: run the five paper scenarios and write the reproduction report.

The report itself (reading run directories, rendering markdown) is
:mod:`vfix.report.reproduction`, which imports neither the scenarios nor the simulator; this
module gives it the two things that need them: the runner
(:func:`vfix.scenarios.run.run_scenario`, figures on, no progress bar, replacing a previous run)
and each scenario file's ``[plant]`` table and description.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from vfix.errors import VfixError
from vfix.report.reproduction import write_report as _write_report

__all__ = ["describe_scenario", "run_paper_scenario", "write_report"]

logger = logging.getLogger(__name__)


def describe_scenario(name: str) -> tuple[dict[str, Any] | None, str]:
    """The ``[plant]`` table (None if the file is not available) and the description of
    scenario ``name`` (a built-in name or a path)."""
    from vfix.scenarios.scenario import load_scenario

    try:
        sc = load_scenario(name)
    except VfixError as exc:
        logger.info("scenario %s not available: %s", name, exc)
        return None, ""
    return dict(sc.data.get("plant", {}) or {}), sc.description


def run_paper_scenario(name: str, run_dir: Path, seed: int | None) -> None:
    """Run scenario ``name`` into ``run_dir`` with figures (replacing a previous run there)."""
    from vfix.scenarios.run import run_scenario

    run_scenario(name, run_dir, seed=seed, figures=True, progress=False, force=True)


def write_report(
    runs_dir: str | Path,
    output_md: str | Path,
    reuse: bool = False,
    seed: int | None = None,
) -> Path:
    """Run (or reuse) the five paper scenarios and write the reproduction report: the
    arguments and the result of :func:`vfix.report.reproduction.write_report`, with this
    module's runner and scenario descriptions."""
    return _write_report(
        runs_dir, output_md, reuse, seed, run=run_paper_scenario, describe=describe_scenario
    )
