# The default walking profile: seed 001's accessibility score (services/routing/cost.py) times length, with mild
# preferences. Factors multiply an edge's cost per metre (>= 1); penalties are metres added once per crossing.
description: seed 001 accessibility weighting, mild preferences
steps_factor: 2.0
steps_without_handrail_factor: 1.0
unlit_factor: 1.0
unpaved_factor: 1.2
crossing_penalty_m: 5
crossing_without_signals_penalty_m: 10
crossing_without_sound_penalty_m: 10
crossing_without_tactile_penalty_m: 0
large_uncontrolled_crossing_penalty_m: 50
large_crossing_lanes: 3
large_crossing_maxspeed_kmh: 50
