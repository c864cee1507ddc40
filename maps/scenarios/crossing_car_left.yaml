name: crossing_car_left
description: >
  Boulevard Princesse Charlotte, Monaco (one way westbound, two lanes, 50 km/h): walk north-east on the north
  sidewalk, cross south at the marked crossing while a car comes from the left in the near lane, and go on east
  along the south sidewalk.
map: monaco.osm.pbf
start: {lat: 43.7415595, lon: 7.4255849}
via:
  - {lat: 43.7416674, lon: 7.4259085, cross: true}
destination: {lat: 43.7416314, lon: 7.4265807}
keep_side: left
duration_s: 150
agent_start_jitter_s: 2.0
agents:
  # 10 m/s in the north lane (the far one from where the walk ends, the near one at the crossing), following the
  # road westward; reaching the crossing about when the walker steps onto it.
  - {kind: car, along_m: 90, offset_m: -5.9, velocity_mps: [-10.0, 0.0], start_s: 29.5, travel_m: 110, follow_road: true}
