# Example: a recorded (or hand-made) platform roll from a CSV file next to this one.
# The CSV has the header line "t_s,value"; time in s, value in SI units (rad here,
# since roll is a rotation).  Linear interpolation; the end values are held
# outside the recorded time range.
description: Platform roll manoeuvre from csv_roll.csv (0 -> 3 deg -> -2 deg -> 0).
duration_s: 40.0
seed: 0
platform:
  roll:
    kind: csv
    path: csv_roll.csv         # relative to this file
metrics:
  window_s: 20.0
