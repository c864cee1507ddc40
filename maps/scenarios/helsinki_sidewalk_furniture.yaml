name: helsinki_sidewalk_furniture
description: >
  Yliopistonkatu, Helsinki: 105 m east along the mapped sidewalk on the street's south side (2.4 m of paving, the
  kerb on the left, shop fronts on the right), with a street lamp, a bollard and a tree on the kerb line, a bin and a
  bench against the fronts, a shop's sign board hung at head height and a car parked at the kerb.
map: helsinki.osm.pbf
start: {lat: 60.1697430, lon: 24.9454426}
destination: {lat: 60.1697825, lon: 24.9473500}
duration_s: 170
# Helsinki 2026: about +10.5 degrees.
declination_deg: 10.5
# The field there (IGRF, 2026): 14.8 uT across, 50.5 down.
field_horizontal_ut: 14.8
field_down_ut: 50.5
obstacles:
  # Kerb side is the left (negative offset): the carriageway's edge is 1.6-1.8 m left of the walk's line.
  - {kind: pole, along_m: 14, offset_m: -1.2}
  - {kind: bin, along_m: 26, offset_m: 0.8}
  - {kind: parked_car, along_m: 40, offset_m: -2.9}
  - {kind: bollard, along_m: 51, offset_m: -1.1}
  - {kind: tree, along_m: 63, offset_m: -1.2}
  - {kind: sign_board, along_m: 76, offset_m: 0.4}
  - {kind: bench, along_m: 89, offset_m: 0.7}
