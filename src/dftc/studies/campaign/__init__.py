"""Fault campaigns: thousands of faulted runs over a fault space and over model and sensor
realisations, on Dask distributed, written as a Parquet dataset, summarised as rates with
confidence intervals and a fault-tolerance envelope (docs/CAMPAIGNS.md).

``load(path)`` / ``resolve(name or path)`` read a campaign file; ``runs(campaign)`` lists its runs'
axes; ``run_campaign(campaign, out, text)`` runs what is missing; ``replay(out, run_id)`` re-runs one.
"""
from __future__ import annotations

from dftc.studies.campaign.expand import chunks, count, runs, scenario_of
from dftc.studies.campaign.spec import SHIPPED_CAMPAIGNS, Campaign, from_dict, load, resolve, shipped_campaign

__all__ = ["Campaign", "SHIPPED_CAMPAIGNS", "chunks", "count", "from_dict", "load", "resolve", "runs", "scenario_of",
           "shipped_campaign", "run_campaign", "replay"]


def run_campaign(*args, **kwargs):
    """execute.run_campaign (imports Dask only when called)."""
    from dftc.studies.campaign.execute import run_campaign as run
    return run(*args, **kwargs)


def replay(*args, **kwargs):
    """replay.replay: one run again, from its recorded axes and seed."""
    from dftc.studies.campaign.replay import replay as again
    return again(*args, **kwargs)
