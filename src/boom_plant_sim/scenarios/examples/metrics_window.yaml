# Example: the metrics window.  Either window_s (the last window_s seconds) or
# last_cycles with period_s (the last last_cycles * period_s seconds); here the
# last 3 cycles of the 0.5 Hz target roll: 24-30 s.
description: Target roll 2 deg at 0.5 Hz, indices over the last 3 cycles.
duration_s: 30.0
seed: 0
target:
  roll:
    kind: sine
    amplitude_deg: 2.0
    frequency_hz: 0.5
metrics:
  last_cycles: 3
  period_s: 2.0
