name: straight
description: >-
  200 m straight two-lane road at 40 km/h (paper Table 4, "Straight"). The car starts 0.3 m left
  of the lane centre: settling and steering calm.
origin: {lat: 35.6990, lon: 128.4560, heading_deg: 90.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 200}
speed:
  - {from: 0, kmh: 40}
start: {s: 0, lateral: 0.3}
