"""Robustness campaigns: many roads x trackers x noise seeds, with statistics and a failure taxonomy."""

from hybridtrack.campaign.runner import CampaignError, discover, run_campaign, run_drive
from hybridtrack.campaign.stats import summarize_campaign, wilson

__all__ = ["CampaignError", "discover", "run_campaign", "run_drive", "summarize_campaign", "wilson"]
