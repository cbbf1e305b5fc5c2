"""The HD map and the scenario library (YAML data files)."""

from hybridtrack.maps.hdmap import HDMap, LaneLayout, RoadInfo
from hybridtrack.maps.scenario import Scenario, builtin_names, load_scenario

__all__ = ["HDMap", "LaneLayout", "RoadInfo", "Scenario", "builtin_names", "load_scenario"]
