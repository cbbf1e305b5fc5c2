# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: autoware-roundabout
description: 'A single-lane roundabout (Istanbul): round the ring and out by the same
  arm'
map:
  file: ../../../shared/data/maps/autoware_validator_roundabout.osm
  route: 18322:18479
