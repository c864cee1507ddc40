name: crossing_car_right
description: >
  Boulevard Princesse Charlotte, Monaco (one way westbound, two lanes, 50 km/h): walk west on the south
  sidewalk, cross north at the marked crossing while a car comes from the right in the near lane, and go on
  along the north sidewalk.
map: monaco.osm.pbf
start: {lat: 43.7416314, lon: 7.4265807}
via:
  - {lat: 43.7416674, lon: 7.4259085, cross: true}
destination: {lat: 43.7415595, lon: 7.4255849}
keep_side: left
duration_s: 180
agent_start_jitter_s: 2.0
agents:
  # 10 m/s in the near (south) lane, following the road; reaching the crossing about when the walker steps onto it.
  - {kind: car, along_m: 0, offset_m: 2.7, velocity_mps: [10.0, 0.0], start_s: 52.8, travel_m: 110, follow_road: true}
