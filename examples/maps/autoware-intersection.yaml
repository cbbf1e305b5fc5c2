# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: autoware-intersection
description: 'Autoware intersection test map: round the rectangular loop'
map:
  file: ../../../shared/data/maps/autoware_test_utils_intersection.osm
  route: 3010622:3008992
