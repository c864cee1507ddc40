name: crowded_walkway
description: >
  Rue Princesse Caroline, Monaco, a pedestrian street: 100 m with people walking toward the user,
  some crossing their path, a bicycle overtaking, and benches and bins along the way.
map: monaco.osm.pbf
start: {lat: 43.7330868, lon: 7.4189065}
destination: {lat: 43.733304, lon: 7.4201142}
duration_s: 180
obstacles:
  - {kind: bench, along_m: 25, offset_m: 1.6}
  - {kind: bin, along_m: 48, offset_m: -1.4}
  - {kind: tree, along_m: 70, offset_m: 2.0}
agents:
  - {kind: pedestrian, along_m: 30, offset_m: 0.1, velocity_mps: [-1.2, 0.0], start_s: 0, travel_m: 45, yields: true}
  - {kind: pedestrian, along_m: 45, offset_m: -0.8, velocity_mps: [-1.3, 0.0], start_s: 5, travel_m: 50, yields: true}
  - {kind: pedestrian, along_m: 55, offset_m: 0.4, velocity_mps: [-1.1, 0.0], start_s: 15, travel_m: 45, yields: true}
  - {kind: pedestrian, along_m: 40, offset_m: -4.0, velocity_mps: [0.0, 1.2], start_s: 28, travel_m: 8}
  # Looking at a phone: does not step aside.
  - {kind: pedestrian, along_m: 75, offset_m: 0.0, velocity_mps: [-1.4, 0.0], start_s: 30, travel_m: 50}
  - {kind: pedestrian, along_m: 65, offset_m: 4.0, velocity_mps: [0.0, -1.0], start_s: 55, travel_m: 8}
  - {kind: bicycle, along_m: 0, offset_m: 1.2, velocity_mps: [4.0, 0.0], start_s: 20, travel_m: 95}
