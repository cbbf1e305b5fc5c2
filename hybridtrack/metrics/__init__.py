"""The paper's metrics and ours, as pure functions of a SimResult (SPEC sections 9 and 10)."""

from hybridtrack.metrics.metrics import METRIC_KEYS, TRACKING_KEYS, summarize

__all__ = ["METRIC_KEYS", "TRACKING_KEYS", "summarize"]
