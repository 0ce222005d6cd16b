# Example: a multisine platform roll (three components) to excite the boom roll
# mode (0.225 Hz) and the frequencies around it in one run.
description: Platform roll multisine 0.05 / 0.225 / 0.8 Hz.
duration_s: 60.0
seed: 0
platform:
  roll:
    kind: multisine
    components:
      - {amplitude_deg: 2.0, frequency_hz: 0.05, phase_deg: 0.0}
      - {amplitude_deg: 1.0, frequency_hz: 0.225, phase_deg: 45.0}
      - {amplitude_deg: 0.5, frequency_hz: 0.8}    # phase_deg defaults to 0
metrics:
  window_s: 40.0
