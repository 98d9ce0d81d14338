"""Parameter and robustness campaigns: case specifications and their execution on Dask.

A campaign file (TOML, ``docs/campaigns.md``) names a base scenario, axes over its keys,
seeds and metrics; :func:`load_campaign` checks it, :meth:`Campaign.cases` expands it
into picklable :class:`Case` objects, :func:`run_case` runs one, and
:func:`run_campaign` runs them all on ``dask.distributed`` into a resumable results
folder. Names load lazily: importing this package imports neither dask nor scipy.
"""

from __future__ import annotations

from flexteleop.core.lazy import lazy_exports

_LAZY = {
    **dict.fromkeys(["Axis", "Campaign", "CampaignScenario", "Case", "apply_overrides",
                     "case_id", "load_campaign", "parse_campaign", "shipped_campaigns"],
                    "flexteleop.campaigns._spec"),
    **dict.fromkeys(["METRICS", "GROWTH_LIMIT", "CampaignResult", "Metric", "RunOutcome"],
                    "flexteleop.campaigns._metrics"),
    **dict.fromkeys(["run_batch", "run_case", "run_scenario"], "flexteleop.campaigns._run"),
    **dict.fromkeys(["CampaignInterrupted", "CampaignSummary", "campaign_provenance",
                     "run_campaign"], "flexteleop.campaigns._execute"),
    **dict.fromkeys(["CampaignPlotData", "campaign_plot_data", "read_results"],
                    "flexteleop.campaigns._plotdata"),
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
