"""A campaign's summary as a markdown section (``vfix report --campaign DIR``)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from vfix.campaign.figures import display_scale
from vfix.errors import ConfigurationError

__all__ = ["campaign_markdown"]


def _num(v: object, scale: float = 1.0) -> str:
    return "—" if v is None else f"{float(v) * scale:.4g}"  # type: ignore[arg-type]


def campaign_markdown(directories: Iterable[str | Path]) -> str:
    """A ``## Campaigns`` section: one table row per campaign directory's ``summary.json``.

    Raises:
        ConfigurationError: a directory has no summary.json (run ``vfix campaign`` first).
    """
    rows = []
    for d in directories:
        path = Path(d) / "summary.json"
        if not path.is_file():
            raise ConfigurationError(
                f"{path} not found: run `vfix campaign ... --out {d}` first",
                name="campaign",
                value=str(d),
            )
        s = json.loads(path.read_text())
        scale, unit = display_scale(s.get("metric"))
        u = f" {unit}" if unit else ""
        run = s.get("run", {})
        rows.append(
            f"| {s.get('scenario')} | {s.get('trials')} | {s.get('metric')} | "
            f"{_num(s.get('bound'), scale)}{u} | {_num(s.get('worst'), scale)}{u} | "
            f"{_num(s.get('p99'), scale)}{u} | {s.get('violations')} | {s.get('failures')} | "
            f"{_num(run.get('trials_per_minute'))} ({run.get('backend')}, "
            f"{run.get('workers')} workers) |"
        )
    head = (
        "## Campaigns\n\n"
        "Randomized trials (`vfix campaign`, docs/campaigns.md): headline figure from plant "
        "truth over all trials.\n\n"
        "| scenario | trials | figure | bound | worst | p99 | over bound | failed | "
        "trials/min |\n|---|---|---|---|---|---|---|---|---|\n"
    )
    return head + "\n".join(rows) + "\n"
