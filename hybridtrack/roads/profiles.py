"""Road profiles: the distributions the random-road generator draws from (docs/scenarios.md).

Every range is (low, high); radii are drawn log-uniformly (tight and wide curves equally often
per octave), everything else uniformly unless a field says otherwise. Rates are per kilometre
of road (Poisson counts).
"""

from __future__ import annotations

from dataclasses import dataclass

from hybridtrack.errors import UnknownNameError

ELEMENTS = ("curve", "s_bend", "hairpin", "roundabout", "intersection")


@dataclass(frozen=True)
class RoadProfile:
    name: str
    description: str
    length: tuple[float, float]  # [m] road before the final straight
    elements: dict[str, float]  # element kind -> relative weight (see ELEMENTS)
    straight: tuple[float, float]  # [m] straight between two elements
    p_straight: float  # probability of a straight between two elements (else they join directly)
    radius: tuple[float, float]  # [m] curve and S-bend radius, log-uniform
    angle: tuple[float, float]  # [deg] turning angle of a curve
    hairpin_radius: tuple[float, float]  # [m]
    speed_cap: tuple[float, float]  # [km/h] the road's speed cap
    a_lat: tuple[float, float]  # [m/s^2] lateral-acceleration budget of the road
    lane_width: tuple[float, float]  # [m]
    same_direction: tuple[float, float, float]  # weights of 1, 2, 3 lanes in our direction
    opposing: tuple[float, float, float]  # weights of 0, 1, 2 opposing lanes
    tunnels_per_km: float
    tunnel_length: tuple[float, float]  # [m]
    gnss_zones_per_km: float  # other degraded-GNSS zones (hillside, urban canyon, trees)
    gnss_zone_length: tuple[float, float]  # [m]
    junctions_per_km: float  # junction mouths on straights (a line missing)
    worn_per_km: float  # stretches of faint or absent paint
    worn_length: tuple[float, float]  # [m]
    p_bank: float  # probability that a curve is banked
    bank_deg: tuple[float, float]  # [deg]


PROFILES: dict[str, RoadProfile] = {
    "mixed": RoadProfile(
        name="mixed",
        description="a bit of everything: town, country road and open road",
        length=(400.0, 1000.0),
        elements={"curve": 0.45, "s_bend": 0.2, "hairpin": 0.07, "roundabout": 0.12, "intersection": 0.16},
        straight=(20.0, 180.0), p_straight=0.75,
        radius=(15.0, 400.0), angle=(15.0, 180.0), hairpin_radius=(12.0, 25.0),
        speed_cap=(40.0, 80.0), a_lat=(1.5, 3.0),
        lane_width=(2.75, 3.75), same_direction=(0.5, 0.35, 0.15), opposing=(0.2, 0.6, 0.2),
        tunnels_per_km=0.6, tunnel_length=(60.0, 350.0),
        gnss_zones_per_km=0.6, gnss_zone_length=(30.0, 200.0),
        junctions_per_km=2.0, worn_per_km=1.5, worn_length=(20.0, 200.0),
        p_bank=0.2, bank_deg=(2.0, 6.0),
    ),
    "urban": RoadProfile(
        name="urban",
        description="tight and slow: short blocks, many junctions, roundabouts and intersections",
        length=(300.0, 700.0),
        elements={"curve": 0.3, "s_bend": 0.1, "hairpin": 0.03, "roundabout": 0.25, "intersection": 0.32},
        straight=(20.0, 120.0), p_straight=0.85,
        radius=(12.0, 150.0), angle=(20.0, 120.0), hairpin_radius=(12.0, 20.0),
        speed_cap=(30.0, 50.0), a_lat=(1.5, 2.5),
        lane_width=(2.75, 3.5), same_direction=(0.45, 0.4, 0.15), opposing=(0.15, 0.45, 0.4),
        tunnels_per_km=0.4, tunnel_length=(50.0, 200.0),
        gnss_zones_per_km=1.5, gnss_zone_length=(30.0, 150.0),
        junctions_per_km=5.0, worn_per_km=2.5, worn_length=(20.0, 120.0),
        p_bank=0.0, bank_deg=(0.0, 0.0),
    ),
    "rural": RoadProfile(
        name="rural",
        description="long and fast: sweeping curves, S-bends, the odd hairpin, tunnels and banking",
        length=(800.0, 1600.0),
        elements={"curve": 0.6, "s_bend": 0.3, "hairpin": 0.05, "roundabout": 0.02, "intersection": 0.03},
        straight=(60.0, 350.0), p_straight=0.7,
        radius=(60.0, 400.0), angle=(10.0, 120.0), hairpin_radius=(15.0, 25.0),
        speed_cap=(70.0, 100.0), a_lat=(1.5, 3.0),
        lane_width=(3.25, 3.75), same_direction=(0.6, 0.3, 0.1), opposing=(0.1, 0.7, 0.2),
        tunnels_per_km=0.5, tunnel_length=(100.0, 500.0),
        gnss_zones_per_km=0.4, gnss_zone_length=(50.0, 250.0),
        junctions_per_km=0.8, worn_per_km=1.0, worn_length=(30.0, 250.0),
        p_bank=0.5, bank_deg=(2.0, 8.0),
    ),
}


def get_profile(name: str) -> RoadProfile:
    if name not in PROFILES:
        raise UnknownNameError("road profile", name, list(PROFILES))
    return PROFILES[name]


__all__ = ["ELEMENTS", "PROFILES", "RoadProfile", "get_profile"]
