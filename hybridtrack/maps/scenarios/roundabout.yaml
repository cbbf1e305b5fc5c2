name: roundabout
description: >-
  Single-lane roundabout of radius 14 m (paper Table 5), a left turn through it: right entry
  curve, 240 degrees of the ring counter-clockwise (about 3/4 round with the entry and exit),
  right exit curve. Ring markings are faint, entry and exit unmarked. An 18 m look-ahead at
  15 km/h is longer than the ring's radius.
origin: {lat: 35.7050, lon: 128.4550, heading_deg: 90.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 40}
  - {type: arc, radius: 18, angle_deg: 45, turn: right}
  - {type: arc, radius: 14, angle_deg: 240, turn: left}
  - {type: arc, radius: 18, angle_deg: 45, turn: right}
  - {type: straight, length: 40}
layout:
  - {from: 40, to: 126.92, width: 5.0, same_direction: 1, opposing: 0, ego: 1}
markings:
  - {from: 40, to: 54.14, which: all, type: none}
  - {from: 54.14, to: 112.78, which: all, type: faint}
  - {from: 112.78, to: 126.92, which: all, type: none}
tags:
  - {from: 40, to: 126.92, tag: roundabout}
speed:
  - {from: 0, kmh: 20}
  - {from: 35, kmh: 15}
  - {from: 127, kmh: 20}
