"""The paper's own results (Tables 4 and 5), shown beside ours by ``hybridtrack bench``.

Units as printed: metres for the RMSEs and distance, degrees for RMSE(yaw) and RMSE(steer).
``None`` is the paper's "-" (the run failed and a safety driver took over, or, in the tunnel,
no GPS-based ground truth). The paper's Hybrid is compared with both of our hybrids.
"""

from __future__ import annotations

COLUMNS = ("success", "rmse_lateral_m", "rmse_longitudinal_m", "distance_m", "rmse_yaw_deg", "rmse_steer_deg")

_T = {
    "straight": {
        "pp-vision": (True, 0.091, 0.019, 0.068, 0.079, 1.314),
        "pp-gps": (True, 0.223, 0.007, 0.155, 0.174, 1.755),
        "stanley-gps": (True, 0.196, 0.065, 0.146, 0.158, 2.406),
        "hybrid": (True, 0.377, 0.049, 0.285, 0.025, 1.300),
    },
    "slight_curve": {
        "pp-vision": (True, 0.027, 0.283, 0.207, 17.742, 2.270),
        "pp-gps": (True, 0.239, 0.577, 0.598, 16.685, 2.894),
        "stanley-gps": (True, 0.131, 0.553, 0.463, 16.247, 3.430),
        "hybrid": (True, 0.027, 0.169, 0.144, 16.933, 1.929),
    },
    "steep_curve": {
        "pp-vision": (True, 0.450, 0.397, 0.522, 57.994, 2.865),
        "pp-gps": (True, 0.129, 0.492, 0.384, 62.959, 3.199),
        "stanley-gps": (True, 0.145, 0.174, 0.166, 63.501, 5.406),
        "hybrid": (True, 0.321, 0.370, 0.414, 52.047, 3.485),
    },
    "junctions": {
        "pp-vision": (True, 0.152, 1.063, 0.862, 0.461, 1.671),
        "pp-gps": (True, 0.029, 0.290, 0.219, 2.871, 2.434),
        "stanley-gps": (True, 0.081, 0.183, 0.142, 0.125, 2.734),
        "hybrid": (True, 0.056, 0.214, 0.157, 0.018, 1.660),
    },
    "roundabout": {
        "pp-vision": (False, None, None, None, None, 8.252),
        "pp-gps": (False, None, None, None, None, 6.431),
        "stanley-gps": (True, 0.415, 0.403, 0.471, 187.166, 5.912),
        "hybrid": (True, 0.232, 0.486, 0.377, 172.815, 5.708),
    },
    "intersection": {
        "pp-vision": (False, None, None, None, None, 6.664),
        "pp-gps": (True, 0.130, 0.263, 0.227, 75.829, 6.046),
        "stanley-gps": (True, 0.424, 0.109, 0.260, 73.313, 5.493),
        "hybrid": (True, 0.439, 0.181, 0.330, 65.093, 5.481),
    },
    "tunnel": {
        "pp-vision": (True, None, None, None, None, 1.935),
        "pp-gps": (False, None, None, None, None, 7.704),
        "stanley-gps": (False, None, None, None, None, 8.305),
        "hybrid": (True, None, None, None, None, 1.911),
    },
}


def paper_result(scenario: str, tracker: str) -> dict | None:
    """The paper's row for one of its seven scenes and methods (hybrid and hybrid-paper share one)."""
    key = "hybrid" if tracker in ("hybrid", "hybrid-paper") else tracker
    row = _T.get(scenario, {}).get(key)
    return None if row is None else dict(zip(COLUMNS, row, strict=True))
