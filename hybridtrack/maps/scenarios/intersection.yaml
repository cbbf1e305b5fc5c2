name: intersection
description: >-
  Left turn of radius 17.5 m across a 4-way intersection of two 4-lane roads at 20 km/h
  (paper Table 5). No markings inside the box; success is judged against the drivable area of
  the box, not the opposing lanes.
origin: {lat: 35.7060, lon: 128.4600, heading_deg: 0.0}
lanes: {width: 3.25, same_direction: 2, opposing: 2, ego: 2}
road:
  - {type: straight, length: 50}
  - {type: straight, length: 6}
  - {type: arc, radius: 17.5, angle_deg: 90, turn: left}
  - {type: straight, length: 6}
  - {type: straight, length: 50}
markings:
  - {from: 50, to: 89.49, which: all, type: none}
tags:
  - {from: 50, to: 89.49, tag: intersection}
corridor:
  - {from: 50, to: 89.49, left: 4.5, right: 6.0}
speed:
  - {from: 0, kmh: 20}
