# A route through one of the real maps in ../shared/data/maps (docs/maps.md); needs the maps extra.
name: karlsruhe-mini-roundabout
description: 'Karlsruhe (real streets): through the mini roundabout'
map:
  file: ../../../shared/data/maps/lanelet2_mapping_example.osm
  route: 45252:45566
  origin:
    lat: 49.0
    lon: 8.4
