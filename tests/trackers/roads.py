"""Small roads built in the tests: one lane each way, 3.5 m, at the campus origin."""

from hybridtrack.maps.scenario import build_scenario


def road(name: str, segments: list[dict], kmh: float = 30):
    """A scenario of these road segments (the scenario format's ``road`` list) at one speed."""
    return build_scenario({"name": name, "origin": {"lat": 35.7, "lon": 128.45, "heading_deg": 0},
                           "lanes": {"width": 3.5, "same_direction": 1, "opposing": 1, "ego": 1},
                           "road": segments, "speed": [{"from": 0, "kmh": kmh}]})


def bend(name: str, radius: float, angle_deg: float, before: float, kmh: float = 30, after: float = 60.0):
    """A straight of ``before`` m, a left arc, and a straight of ``after`` m."""
    return road(name, [{"type": "straight", "length": before},
                       {"type": "arc", "radius": radius, "angle_deg": angle_deg, "turn": "left"},
                       {"type": "straight", "length": after}], kmh)
