name: steep_curve
description: >-
  Right curve of radius 53 m at 30 km/h on a two-lane road (paper Table 4, "Steep curve"):
  the camera sees the far field of the curve poorly. Not "complex" (R > 30 m).
origin: {lat: 35.7030, lon: 128.4520, heading_deg: 180.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 40}
  - {type: clothoid, length: 15, curvature_start: 0.0, curvature_end: -0.018868}
  - {type: arc, radius: 53, angle_deg: 75, turn: right}
  - {type: clothoid, length: 15, curvature_start: -0.018868, curvature_end: 0.0}
  - {type: straight, length: 40}
speed:
  - {from: 0, kmh: 30}
