"""The terminal progress bars of ``vfix run`` and ``vfix campaign`` (in :mod:`vfix._progress`,
which :func:`vfix.scenarios.run.run_scenario` uses too; this name is kept)."""

from vfix._progress import CampaignBar, ProgressBar

__all__ = ["CampaignBar", "ProgressBar"]
