name: slight_curve
description: >-
  Left curve of radius 157.5 m with clothoid transitions on a two-lane road at 40 km/h
  (paper Table 4, "Slight curve"): every tracker should manage.
origin: {lat: 35.7010, lon: 128.4530, heading_deg: 0.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 40}
  - {type: clothoid, length: 20, curvature_start: 0.0, curvature_end: 0.006349}
  - {type: arc, radius: 157.5, angle_deg: 50, turn: left}
  - {type: clothoid, length: 20, curvature_start: 0.006349, curvature_end: 0.0}
  - {type: straight, length: 40}
speed:
  - {from: 0, kmh: 40}
