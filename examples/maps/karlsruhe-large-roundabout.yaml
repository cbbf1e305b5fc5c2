# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: karlsruhe-large-roundabout
description: 'Karlsruhe: once round the large two-lane roundabout'
map:
  file: ../../../shared/data/maps/lanelet2_mapping_example.osm
  route: 4819270741178254817:9037740909199276460
  origin:
    lat: 49.0
    lon: 8.4
