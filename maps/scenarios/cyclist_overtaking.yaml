name: cyclist_overtaking
description: >
  Avenue de Grande-Bretagne, Monaco: the straight sidewalk, empty, and a cyclist riding on it who overtakes the
  walker from behind at 5 m/s, passing close on the road side.
map: monaco.osm.pbf
start: {lat: 43.7416925, lon: 7.4281807}
destination: {lat: 43.7423051, lon: 7.4285268}
duration_s: 150
agent_start_jitter_s: 2.0
agents:
  # 0.9 m left of the walker's line: 0.35 m between the bicycle's side and the walker's body. It sets off from the
  # walk's start 2 s after the walker is 8 m along, and passes it about 12 m along.
  - {kind: bicycle, along_m: 0, offset_m: -0.9, velocity_mps: [5.0, 0.0], start_s: 2.0, after_walked_m: 8, travel_m: 72, follow_road: true}
