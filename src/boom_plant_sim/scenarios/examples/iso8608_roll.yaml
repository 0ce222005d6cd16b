# Example: platform roll and heave of a sprayer driving at 4 m/s over an ISO 8608
# class B road (wheel tracks 2.0 m apart).  Roll and heave use the same road
# (same class, speed and seed), so they are consistent: roll from the left/right
# track difference, heave from their mean.
description: ISO 8608 class B road at 4 m/s, track 2 m; platform roll and heave.
duration_s: 60.0
seed: 7                        # also the road seed, since the profiles set none
platform:
  roll:
    kind: iso8608
    road_class: B
    speed_mps: 4.0
    track_m: 2.0
  heave:
    kind: iso8608
    road_class: B
    speed_mps: 4.0
    track_m: 2.0               # accepted for symmetry with roll; heave does not use it
metrics:
  window_s: 30.0
