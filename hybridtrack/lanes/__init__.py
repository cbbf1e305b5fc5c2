"""Fast optimal lane processing (paper Algorithm 1): label image -> top view -> fits -> vision path."""

from hybridtrack.lanes.pipeline import LaneFit, LaneProcessor, LaneProcessorConfig, LaneResult
from hybridtrack.lanes.topview import TopView

__all__ = ["LaneFit", "LaneProcessor", "LaneProcessorConfig", "LaneResult", "TopView"]
