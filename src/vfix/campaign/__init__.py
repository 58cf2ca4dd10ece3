"""Campaigns: many randomized trials or a parameter sweep of one scenario (docs/campaigns.md).

``vfix campaign SCENARIO --trials N --workers W --out DIR`` runs them on a local process pool
or on Ray; :func:`run_campaign` is the Python entry point.
"""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "CampaignSpec": ".spec",
        "load_campaign_spec": ".spec",
        "trial_seed": ".spec",
        "TrialTask": ".trial",
        "run_trial": ".trial",
        "run_campaign": ".campaign",
        "rerun_trial": ".campaign",
        "load_results": ".campaign",
        "campaign_markdown": ".markdown",
    },
)
