name: helsinki_esplanadi_crossing
description: >
  Esplanadi, Helsinki: walk south on the path along the park's east end beside Unioninkatu (a tram street), cross
  Eteläesplanadi (three lanes, one way) at its marked crossing, turn right onto the wide sidewalk on the street's
  south side (street lamps and trees on the kerb line, a bin), meet a person walking the other way, and cross
  Fabianinkatu straight on at its crossing.
map: helsinki.osm.pbf
start: {lat: 60.1677700, lon: 24.9509050}
via:
  - {lat: 60.1672200, lon: 24.9509250, cross: true}
destination: {lat: 60.1671500, lon: 24.9494000}
duration_s: 330
# Helsinki 2026: about +10.5 degrees.
declination_deg: 10.5
# The field there (IGRF, 2026): 14.8 uT across, 50.5 down.
field_horizontal_ut: 14.8
field_down_ut: 50.5
agent_start_jitter_s: 2.0
obstacles:
  # The park path is 2.4 m wide; beyond it, grass.
  - {kind: bin, along_m: 22, offset_m: 0.9}
  # Eteläesplanadi's south sidewalk: the kerb is 3.0-3.4 m right of the walk's line, the facades' side on the left.
  - {kind: pole, along_m: 80, offset_m: 2.8}
  - {kind: tree, along_m: 95, offset_m: 2.7}
  - {kind: bin, along_m: 103, offset_m: -0.8}
  - {kind: pole, along_m: 120, offset_m: 2.7}
agents:
  # Walks toward the walker on the sidewalk and steps aside; it sets off when the walker has turned the corner.
  - {kind: pedestrian, along_m: 118, offset_m: 0.3, velocity_mps: [-1.2, 0.0], start_s: 0, after_walked_m: 72, travel_m: 40, yields: true}
