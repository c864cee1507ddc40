name: andorra_crossing_people
description: >
  Avinguda de Joan Martí, Encamp (Andorra): north-east along the narrow south-east sidewalk, meeting a person
  walking the other way, cross to the north-west sidewalk at the zebra crossing, and go on up the street with a
  cyclist overtaking in the lane beside the kerb and another person coming down the sidewalk.
map: andorra.osm.pbf
start: {lat: 42.5339897, lon: 1.5805606}
via:
  - {lat: 42.5342354, lon: 1.5807327, cross: true}
destination: {lat: 42.5347675, lon: 1.5810802}
duration_s: 240
# Andorra 2026: about +1.8 degrees.
declination_deg: 1.8
# The field there (IGRF, 2026): 24.5 uT across, 39.3 down.
field_horizontal_ut: 24.5
field_down_ut: 39.3
agent_start_jitter_s: 2.0
obstacles:
  - {kind: pole, along_m: 20, offset_m: -0.85}
  - {kind: bollard, along_m: 66, offset_m: 0.9}
agents:
  # Down the south-east sidewalk toward the walker; steps aside.
  - {kind: pedestrian, along_m: 26, offset_m: 0.2, velocity_mps: [-1.2, 0.0], start_s: 0, after_walked_m: 3, travel_m: 30, yields: true}
  # In the lane 0.8 m from the north-west kerb, 14 m behind the walker when it sets off; passes it at 5 m/s.
  - {kind: bicycle, along_m: 46, offset_m: 2.0, velocity_mps: [5.0, 0.0], start_s: 0, after_walked_m: 60, travel_m: 60, follow_road: true}
  # Down the north-west sidewalk toward the walker; steps aside.
  - {kind: pedestrian, along_m: 100, offset_m: -0.2, velocity_mps: [-1.1, 0.0], start_s: 0, after_walked_m: 62, travel_m: 40, yields: true}
