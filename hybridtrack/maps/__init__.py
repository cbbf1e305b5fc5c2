"""The HD map and the scenario library (YAML data files)."""

from hybridtrack.maps.hdmap import HDMap, LaneLayout, RoadInfo
from hybridtrack.maps.scenario import Scenario, build_scenario, builtin_names, load_scenario

__all__ = ["HDMap", "LaneLayout", "RoadInfo", "Scenario", "build_scenario", "builtin_names", "load_scenario"]
