# Fault injection on field-like motion: platform roll and heave of a sprayer at 4 m/s on an
# ISO 8608 class C road (track 2 m; scenarios/examples/iso8608_roll.yaml has class B),
# 10 s; the left height sensor publishes nothing for 6 s from t = 3 s. Longer than the roll
# estimator's single_sensor_max_s (5 s): 5 s of single-sensor estimates (the right sensor and the
# centre height of the last two-sensor fit; the heave makes that centre height wrong by up to a
# few cm), then hold_max_s, then invalid and the valve at null until the sensor is back at 9 s.
# Used by tests/system/test_sensor_faults.py; keys in docs/SCENARIOS.md (faults).
# Run: .venv/bin/boom_graph run --scenario <this file>
name: iso8608c_dropout_6s
description: >-
  ISO 8608 class C road at 4 m/s (platform roll and heave); the left height sensor publishes
  nothing for 6 s at t = 3 s (single-sensor mode for 5 s, then hold, invalid, null).
duration_s: 10.0
control_period_s: 0.0005
seed: 7
platform:
  roll: {kind: iso8608, road_class: C, speed_mps: 4.0, track_m: 2.0}
  heave: {kind: iso8608, road_class: C, speed_mps: 4.0, track_m: 2.0}
target:
  roll: {kind: zero}
plant:                          # as paper_tc1.yaml: truth / nominal
  bulk_modulus_scale: 1.4
  leakage_scale: 1.5
  viscous_friction_scale: 0.7
  coulomb_friction_scale: 1.3
  disturbance_force_scale: 1.5
metrics:
  window_s: 10.0                # the whole run: the fault is what is measured
faults:
  - {kind: dropout, sensor: left, start_s: 3.0, duration_s: 6.0}
