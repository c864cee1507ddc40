name: head_height_kerb
description: >
  Avenue de Grande-Bretagne, Monaco, the stretch north of the straight-sidewalk scenario: a sign board
  and a tree branch at head height over the sidewalk (a white cane passes under them), a step down in
  the sidewalk, and a car parked across the kerb line.
map: monaco.osm.pbf
start: {lat: 43.7423051, lon: 7.4285268}
destination: {lat: 43.7429618, lon: 7.4287392}
duration_s: 150
obstacles:
  - {kind: sign_board, along_m: 14, offset_m: 0.0}
  - {kind: branch, along_m: 30, offset_m: 0.3}
  - {kind: drop_off, along_m: 45, offset_m: 0.0, length_m: 1.2, width_m: 2.6, height_m: 0.2}
  - {kind: parked_car, along_m: 58, offset_m: -3.0}
