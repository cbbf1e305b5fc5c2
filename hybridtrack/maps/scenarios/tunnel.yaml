name: tunnel
description: >-
  250 m tunnel with good markings on a gentle curve (paper Table 5). Inside there is no RTK:
  plain GPS fix, HDOP 4.5, the position drifts. After the exit RTK fixed returns only after
  10-60 s (paper Table 1), so GNSS stays unreliable for a while.
origin: {lat: 35.6980, lon: 128.4500, heading_deg: 90.0}
lanes: {width: 3.5, same_direction: 1, opposing: 1, ego: 1}
road:
  - {type: straight, length: 60}
  - {type: straight, length: 20}
  - {type: arc, radius: 300, angle_deg: 40, turn: left}
  - {type: straight, length: 20}
  - {type: straight, length: 80}
tags:
  - {from: 60, to: 309.44, tag: tunnel}
gnss:
  - {from: 60, to: 309.44, quality: 1, hdop: 4.5, drift: 0.5}
speed:
  - {from: 0, kmh: 40}
