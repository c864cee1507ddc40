name: andorra_narrow_sidewalk
description: >
  Avinguda de Joan Martí, Encamp (Andorra), the old main road through the town: 150 m north-east along the
  narrow sidewalk on its south-east side (2.2 m, shop fronts on the right, two lanes on the left), past two
  zebra crossings, with street lamps and bollards on the kerb line, a sign on a kerb post at head height, a car
  parked at the kerb, a bin against a front and a step down across the sidewalk where the street falls away.
map: andorra.osm.pbf
start: {lat: 42.5330044, lon: 1.5786062}
destination: {lat: 42.5336274, lon: 1.5801994}
duration_s: 300
# Andorra 2026: about +1.8 degrees.
declination_deg: 1.8
# The field there (IGRF, 2026): 24.5 uT across, 39.3 down.
field_horizontal_ut: 24.5
field_down_ut: 39.3
obstacles:
  # The kerb is about 1.2 m left of the walk's line, the sidewalk's inner edge 1.1 m right of it.
  - {kind: pole, along_m: 12, offset_m: -0.85}
  - {kind: sign_board, along_m: 26, offset_m: -0.35}
  - {kind: parked_car, along_m: 40, offset_m: -2.2}
  - {kind: bollard, along_m: 53, offset_m: -0.9}
  - {kind: bin, along_m: 72, offset_m: 0.75}
  - {kind: drop_off, along_m: 96, offset_m: 0.0, length_m: 1.2, width_m: 2.4, height_m: 0.15}
  - {kind: pole, along_m: 116, offset_m: -0.85}
  - {kind: bollard, along_m: 130, offset_m: -0.9}
