# Test condition 1 of Cui et al., "Adaptive robust control of an active boom
# roll suspension" (Advances in Mechanical Engineering, DOI 10.1177/1687814018825012),
# section "Performance indices and test conditions": sinusoidal perturbation.
#
#   platform roll  3 sin(0.2 pi t) deg  (0.1 Hz), flat still target.
#   Indices over the last two cycles.  Paper: PI M_e ~ 0.488 deg, ARC M_e = 0.176 deg,
#   passive boom roll amplitude 3.21 deg.
#
# Duration 40 s = 2 cycles to settle + the 2 measured cycles (metrics window 20-40 s).
# The boom roll mode of the paper's identified suspension model (0.225 Hz, damping
# ratio 0.295) decays with a time constant of 1 / (0.295 * 1.412 rad/s) = 2.4 s, so by
# t = 20 s the start transient has fallen by e^-8.
name: paper_tc1
description: >-
  Paper test condition 1: platform roll 3 sin(0.2 pi t) deg (0.1 Hz), flat still target,
  indices over the last two cycles.
duration_s: 40.0
control_period_s: 0.0005   # the rig computer's 0.5 ms sample time
seed: 1

platform:
  roll:
    kind: sine
    amplitude_deg: 3.0
    frequency_hz: 0.1

target:
  roll:
    kind: zero               # flat, still target

plant:                        # each value: truth / nominal (controller design model)
  bulk_modulus_scale: 1.4       # truth / nominal
  leakage_scale: 1.5            # truth / nominal
  viscous_friction_scale: 0.7   # truth / nominal
  coulomb_friction_scale: 1.3   # truth / nominal
  disturbance_force_scale: 1.5  # truth / nominal

metrics:
  last_cycles: 2
  period_s: 10.0              # 1 / 0.1 Hz
