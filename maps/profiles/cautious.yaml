# For a user who would rather walk further than take steps, unlit or unpaved ways, or cross without an
# accessible signal: long detours for signalised crossings with sound and tactile paving.
description: avoid steps, unlit and unpaved ways; strongly prefer signalised crossings with sound
steps_factor: 10.0
steps_without_handrail_factor: 1.5
unlit_factor: 1.5
unpaved_factor: 2.0
crossing_penalty_m: 10
crossing_without_signals_penalty_m: 40
crossing_without_sound_penalty_m: 60
crossing_without_tactile_penalty_m: 20
large_uncontrolled_crossing_penalty_m: 300
large_crossing_lanes: 3
large_crossing_maxspeed_kmh: 50
