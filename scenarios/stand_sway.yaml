# Stand on flat ground and sway the base (lateral and yaw sinusoids) from t = 3 s.
name: stand_sway
duration_s: 12
gait: stand
start: {x: 0.0, y: 0.0, yaw_deg: 0}
base_motion: {type: sway, lateral_m: 0.05, yaw_deg: 10, freq_hz: 0.5, start_s: 3}
