# Example: sine profiles on several platform DOFs.
# Rotations take *_deg keys, translations *_m keys; values are converted to SI on loading.
description: Platform roll 4 deg at 0.2 Hz with a 1 deg offset, plus 20 mm heave at 1.5 Hz.
duration_s: 30.0
seed: 0
platform:
  roll:
    kind: sine
    amplitude_deg: 4.0
    frequency_hz: 0.2
    phase_deg: 90.0          # starts at the crest: roll(0) = offset + amplitude
    offset_deg: 1.0
  heave:
    kind: sine
    amplitude_m: 0.02
    frequency_hz: 1.5
# No metrics section: the default window is the last 2 cycles of the slowest
# periodic input (0.2 Hz -> 2 x 5 s = 20-30 s).
