# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: autoware-common
description: 'Autoware common test map: a turn, then straight through a signalised
  intersection'
map:
  file: ../../../shared/data/maps/autoware_test_utils_common.osm
  route: 17:10333
