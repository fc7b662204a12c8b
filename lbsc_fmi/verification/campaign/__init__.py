"""Verification campaigns, statistical (i.i.d. scenarios) and search (hypothesis-driven):
:func:`run_campaign` (:mod:`.run`) and what a caller needs around it."""

from __future__ import annotations

from lbsc_fmi.verification.campaign.options import (
    CampaignDefinition,
    CampaignOptions,
    load_campaign,
)
from lbsc_fmi.verification.campaign.plan import CampaignPlan, resolve_plan
from lbsc_fmi.verification.campaign.run import run_campaign
from lbsc_fmi.verification.campaign.tracing import trace
from lbsc_fmi.verification.results.replay import load_replay

__all__ = [
    "CampaignDefinition",
    "CampaignOptions",
    "CampaignPlan",
    "load_campaign",
    "load_replay",
    "resolve_plan",
    "run_campaign",
    "trace",
]
