name: person_crossing_path
description: >
  Rue Princesse Caroline, Monaco, a pedestrian street: a person walks across the user's path from the right at
  1.3 m/s, just ahead of the user, without stepping aside.
map: monaco.osm.pbf
start: {lat: 43.7330868, lon: 7.4189065}
destination: {lat: 43.733304, lon: 7.4201142}
duration_s: 150
agent_start_jitter_s: 2.0
agents:
  # From 2.8 m right of the walk to 2.8 m left of it, 30 m along; it sets off 2.4 s after the walker is 24 m along,
  # to cross the walker's line when the walker is about 1.5 m short of it.
  - {kind: pedestrian, along_m: 30, offset_m: 2.8, velocity_mps: [0.0, -1.3], start_s: 2.4, after_walked_m: 24, travel_m: 5.6}
