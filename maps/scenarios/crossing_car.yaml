name: crossing_car
description: >
  Avenue de la Quarantaine, Monaco (50 km/h): walk east on the south sidewalk, cross at the marked
  crossing while a car approaches from behind in the near lane, and go on along the north sidewalk.
map: monaco.osm.pbf
start: {lat: 43.7322567, lon: 7.4240525}
via:
  - {lat: 43.7323509, lon: 7.4246021, cross: true}
destination: {lat: 43.7325052, lon: 7.4252469}
duration_s: 180
agents:
  # 10 m/s in the near lane, reaching the crossing about when the walker steps onto it.
  - {kind: car, along_m: 2, offset_m: -2.7, velocity_mps: [10.0, 0.0], start_s: 45.5, travel_m: 90, follow_road: true}
