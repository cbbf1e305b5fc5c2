name: junctions
description: >-
  300 m straight two-lane road with three 3-way junctions (paper Table 5); the edge line or the
  centre line is absent over each 25 m junction mouth, so the vision path breaks there.
origin: {lat: 35.7000, lon: 128.4580, heading_deg: 90.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 300}
markings:
  - {from: 55, to: 80, which: right, type: none}
  - {from: 135, to: 160, which: left, type: none}
  - {from: 215, to: 240, which: right, type: none}
tags:
  - {from: 55, to: 80, tag: junction}
  - {from: 135, to: 160, tag: junction}
  - {from: 215, to: 240, tag: junction}
speed:
  - {from: 0, kmh: 40}
