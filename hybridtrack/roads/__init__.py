"""Random roads in the scenario format: profiles and the generator (``hybridtrack roads``)."""

from hybridtrack.roads.generate import (
    GeneratedRoads,
    RoadGenerationError,
    check_generate,
    generate_road,
    generate_roads,
    road_name,
)
from hybridtrack.roads.profiles import PROFILES, RoadProfile, get_profile

__all__ = ["PROFILES", "GeneratedRoads", "RoadGenerationError", "RoadProfile", "check_generate", "generate_road",
           "generate_roads", "get_profile", "road_name"]
