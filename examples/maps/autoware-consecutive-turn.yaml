# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: autoware-consecutive-turn
description: 'Autoware: a rounded-rectangle loop and a tight S-shaped connector'
map:
  file: ../../../shared/data/maps/autoware_test_utils_consecutive_turn.osm
  route: 498:493
