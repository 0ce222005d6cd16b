# Test condition 2 of Cui et al., "Adaptive robust control of an active boom
# roll suspension" (Advances in Mechanical Engineering, DOI 10.1177/1687814018825012),
# section "Performance indices and test conditions": trajectory tracking.
#
#   still platform; target roll  beta_1d(t) = 3 atan(sin(0.4 pi t)) (1 - exp(-t)) deg
#   (0.2 Hz).  Note the paper's normalisation: amplitude_deg multiplies atan(...)
#   directly, so the settled peak is 3 * pi / 4 = 2.356 deg.
#   Indices over the last two cycles.  Paper: all PI indices larger than in test 1;
#   ARC slightly larger than in test 1.
#
# Duration 30 s, metrics window 20-30 s (last two 5 s cycles): the fade-in
# (1 - exp(-t)) is complete to e^-20 and the boom roll transient of the paper's
# identified suspension model (time constant 2.4 s) has decayed.
name: paper_tc2
description: >-
  Paper test condition 2: still platform, target roll 3 atan(sin(0.4 pi t)) (1 - exp(-t)) deg
  (0.2 Hz), indices over the last two cycles.
duration_s: 30.0
control_period_s: 0.0005   # the rig computer's 0.5 ms sample time
seed: 1

# platform: absent = still (all six DOFs zero)

target:
  roll:
    kind: paper_tc2
    amplitude_deg: 3.0
    frequency_hz: 0.2

plant:                        # each value: truth / nominal (controller design model)
  bulk_modulus_scale: 1.4       # truth / nominal
  leakage_scale: 1.5            # truth / nominal
  viscous_friction_scale: 0.7   # truth / nominal
  coulomb_friction_scale: 1.3   # truth / nominal
  disturbance_force_scale: 1.5  # truth / nominal

metrics:
  last_cycles: 2
  period_s: 5.0               # 1 / 0.2 Hz
