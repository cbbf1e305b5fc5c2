name: circuit
description: >-
  High-speed circuit (paper section IV): a three-lane one-way oval whose banked curves have a
  radius of 100 m, driven in the middle lane at 100 km/h on the straights and 80 km/h in the
  curves.
origin: {lat: 35.6900, lon: 128.4700, heading_deg: 0.0}
lanes: {width: 3.5, same_direction: 3, opposing: 0, ego: 2}
road:
  - {type: straight, length: 300}
  - {type: clothoid, length: 40, curvature_start: 0.0, curvature_end: 0.01}
  - {type: arc, radius: 100, angle_deg: 157.0817, turn: left}
  - {type: clothoid, length: 40, curvature_start: 0.01, curvature_end: 0.0}
  - {type: straight, length: 300}
  - {type: clothoid, length: 40, curvature_start: 0.0, curvature_end: 0.01}
  - {type: arc, radius: 100, angle_deg: 157.0817, turn: left}
  - {type: clothoid, length: 40, curvature_start: 0.01, curvature_end: 0.0}
bank:
  - {from: 300, to: 654.16, deg: 8}
  - {from: 954.16, to: 1308.32, deg: 8}
speed:
  - {from: 0, kmh: 100}
  - {from: 300, kmh: 80}
  - {from: 654.16, kmh: 100}
  - {from: 954.16, kmh: 80}
