name: roundabout
description: >-
  Single-lane roundabout of radius 14 m (paper Table 5): right entry curve, about 3/4 of the
  ring counter-clockwise, right exit curve. Ring markings are faint, entry and exit unmarked.
  A 18 m look-ahead at 15 km/h is longer than the ring's radius.
origin: {lat: 35.7050, lon: 128.4550, heading_deg: 90.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 40}
  - {type: arc, radius: 20, angle_deg: 30, turn: right}
  - {type: arc, radius: 14, angle_deg: 270, turn: left}
  - {type: arc, radius: 20, angle_deg: 30, turn: right}
  - {type: straight, length: 40}
layout:
  - {from: 40, to: 126.91, width: 5.0, same_direction: 1, opposing: 0, ego: 1}
markings:
  - {from: 40, to: 50.47, which: all, type: none}
  - {from: 50.47, to: 116.44, which: all, type: faint}
  - {from: 116.44, to: 126.91, which: all, type: none}
tags:
  - {from: 40, to: 126.91, tag: roundabout}
speed:
  - {from: 0, kmh: 20}
  - {from: 35, kmh: 15}
  - {from: 127, kmh: 20}
