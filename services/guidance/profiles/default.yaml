# Guidance profile: one user's preferences and thresholds (services/guidance/commands.py, Profile).
# Unknown keys are errors. Copy this file, change what differs, and point the guidance service at it.
name: default
verbosity: key_phrases        # beeps_only | key_phrases | all
beacon_muted: false
urgent_range_m: 2.0           # seed 004: urgent below this when approaching
immediate_range_m: 1.0        # urgent below this whatever the motion
path_half_width_m: 0.5        # ... and only in the walking path: this far either side of the user's line
warning_range_m: 5.0          # nothing further is told
approach_speed_mps: 0.2       # closing faster than this: approaching; opening faster: departing
speech_interval_s: 2.0        # seed 004: no speech more often, except a new urgent hazard
beacon_period_s: 0.5          # seed 001: a 50 ms sound every 500 ms
beacon_diffuse_ratio: 0.35    # position error / distance to the waypoint: diffuse beacon above this
beacon_silent_ratio: 1.0      # ... and silent above this
beep_period_s: 1.0            # an unchanged hazard beeps again after this long
urgent_beep_period_s: 0.5
lateral_beep_period_s: 4.0    # an unchanged hazard in a lateral sector (a wall alongside)
beep_smooth_rate: false       # seed 002 6.3: repetition rate rising smoothly with nearness, not by band
position_warn_m: 10.0         # say so when the position is worse than this
crossing_announce_m: 10.0     # announce a crossing this far before it (plus the position's accuracy)
mover_warn_s: 5.0             # a mover passing nearer than mover_pass_m sooner than this is urgent, at any range
mover_pass_m: 1.5
pass_side: right              # someone coming head-on is passed on this side, unless they come on it
crossing_scan_s: 6.0          # at a crossing's kerb: "no vehicle seen" after this long with none approaching
bearing_hysteresis_deg: 5.0   # a hazard leaves its bin only this far past an edge ...
range_hysteresis_m: 0.25
min_hold_s: 0.5               # ... and after this long there (closer bands at once)
