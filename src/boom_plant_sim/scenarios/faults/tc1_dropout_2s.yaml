# Fault injection on the paper's test condition 1 (scenarios/paper_tc1.yaml), 10 s.
# Used by tests/system/test_sensor_faults.py (stop_state: the controller's tests); keys in
# docs/SCENARIOS.md (faults). Run: .venv/bin/boom_graph run --scenario <this file>
name: tc1_dropout_2s
description: >-
  Paper test 1 input; the left height sensor publishes nothing for 2 s at t = 5 s (longer than
  hold_max_s: held, then invalid, the valve at null, the boom swings passively, then re-
  engages).
duration_s: 10.0
control_period_s: 0.0005
seed: 1
platform:
  roll: {kind: sine, amplitude_deg: 3.0, frequency_hz: 0.1}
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
  - {kind: dropout, sensor: left, start_s: 5.0, duration_s: 2.0}
