# Example: sensor imperfections and height sensor dropouts.  The left laser height
# sensor gives no reading for 0.5 s at t = 12 s, the right one for 2 s at t = 20 s.
description: Paper test 1 input with noisier sensors and two height sensor dropouts.
duration_s: 40.0
seed: 3
platform:
  roll:
    kind: sine
    amplitude_deg: 3.0
    frequency_hz: 0.1
sensors:
  height_noise_std_m: 1.0e-3        # twice the default (dusty field conditions)
  height_quantization_m: 0.1e-3
  position_noise_std_m: 1.25e-6
  position_quantization_m: 3.05e-6  # position read over the 16-bit A/D, +-100 mm stroke
  pressure_noise_std_pa: 0.5e5
  pressure_quantization_pa: 305.0
  dropouts:
    - {sensor: left, start_s: 12.0, duration_s: 0.5}
    - {sensor: right, start_s: 20.0, duration_s: 2.0}
