name: shuttle
description: >-
  The whole route: every scene of SPEC section 8 chained into one drive (the paper's DGIST
  shuttle route, plus the high-speed circuit), with each scene's lanes, markings, tags, GNSS
  zones and speeds.
origin: {lat: 35.7000, lon: 128.4500, heading_deg: 90.0}
parts: [straight, slight_curve, junctions, steep_curve, roundabout, intersection, tunnel, circuit]
