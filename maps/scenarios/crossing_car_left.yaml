name: crossing_car_left
description: >
  Avenue de Monte-Carlo, Monaco (one way, one lane, 30 km/h; the route knows its zebra crossing): walk east on
  the south sidewalk, cross north at the zebra while a car comes from the left (from Avenue d'Ostende) in the lane,
  and go on along the north sidewalk.
map: monaco.osm.pbf
start: {lat: 43.7377800, lon: 7.4262414}
via:
  - {lat: 43.7379149, lon: 7.4269136, cross: true}
destination: {lat: 43.7380587, lon: 7.4272994}
duration_s: 200
agent_start_jitter_s: 2.0
agents:
  # 8 m/s in the eastbound lane, 55 m off, following the road; it sets off when the walker is 10 m from the
  # crossing, to reach the crossing about when the walker steps onto it in the closed loop (slower at the kerb than
  # alone: it is warned of the kerb).
  - {kind: car, along_m: 0, offset_m: -4.8, velocity_mps: [8.0, 0.0], start_s: 10.0, after_walked_m: 50.5, travel_m: 100, follow_road: true}
