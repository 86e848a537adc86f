# A shorter trot segment on flat ground: 1.0 s, 0.25 m ahead, from standing (0.25 s nominal
# swings). The optimizer shortens the swings to the 0.2 s minimum; with the 0.1 s dynamics grid
# that leaves ~44 N rms SRBD residual between samples (the 1.2 s trot: ~19 N), measured.
name: trot_1.0s_flat
horizon_s: 1.0
max_iterations: 100
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.25, y: 0.0, yaw_deg: 0}
gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.25, 0.5, 0.5, 0.25], swing_height: 0.08}
