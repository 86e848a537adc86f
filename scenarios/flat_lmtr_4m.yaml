# LMTR on flat ground: 4 m forward (the paper's hardware run reached 0.7 m/s).
name: flat_lmtr_4m
duration_s: 14
gait: lmtr
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 4.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
