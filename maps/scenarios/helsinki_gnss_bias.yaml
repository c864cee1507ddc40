name: helsinki_gnss_bias
description: >
  Yliopistonkatu, Helsinki: 105 m east along the sidewalk on the street's south side (2.4 m of paving, the kerb on
  the left, shop fronts on the right), by a user who walks where the beacon points. From 15 m to 90 m the fixes lie
  3.5 m toward the shop fronts (reflections off the facades), so the route's line seems to lie toward the road and
  the beacon points across the kerb: only segmentation keeps the walker on the sidewalk.
map: helsinki.osm.pbf
start: {lat: 60.1697430, lon: 24.9454426}
destination: {lat: 60.1697825, lon: 24.9473500}
duration_s: 300
# Helsinki 2026: about +10.5 degrees.
declination_deg: 10.5
# The field there (IGRF, 2026): 14.8 uT across, 50.5 down.
field_horizontal_ut: 14.8
field_down_ut: 50.5
# A user who keeps to the kerb line walks slowly (0.4 m/s where the cane touches the edge): up to 300 s.
# A good receiver (1.5 m) with a biased stretch, so the bias is what leads the walker, not the noise.
gnss_sigma_m: 1.5
gnss_bias: {from_m: 15, to_m: 90, right_m: 3.5}
walker_steers_by: beacon
