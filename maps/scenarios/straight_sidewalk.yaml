name: straight_sidewalk
description: >
  Avenue de Grande-Bretagne, Monaco: 75 m of straight sidewalk between two zebra crossings, with a
  pole, a bollard, a bin, a tree and a bench on the sidewalk and a car parked at the kerb.
map: monaco.osm.pbf
start: {lat: 43.7416925, lon: 7.4281807}
destination: {lat: 43.7423051, lon: 7.4285268}
duration_s: 150
obstacles:
  - {kind: pole, along_m: 12, offset_m: 0.2}
  - {kind: bollard, along_m: 22, offset_m: -0.3}
  - {kind: parked_car, along_m: 30, offset_m: -3.2}
  - {kind: bin, along_m: 34, offset_m: 0.4}
  - {kind: tree, along_m: 45, offset_m: -0.5}
  - {kind: bench, along_m: 56, offset_m: 0.3}
