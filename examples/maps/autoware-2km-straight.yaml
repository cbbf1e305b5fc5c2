# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: autoware-2km-straight
description: 'Autoware: a 2 km straight, two lanes our way'
map:
  file: ../../../shared/data/maps/autoware_test_utils_2km_test.osm
  route: 4458:9837
