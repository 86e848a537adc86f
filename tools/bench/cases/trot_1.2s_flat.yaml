# The paper's 1.2 s trot segment on flat ground, 0.3 m ahead, from standing.
name: trot_1.2s_flat
horizon_s: 1.2
max_iterations: 100
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.3, y: 0.0, yaw_deg: 0}
gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.25, 0.5, 0.5, 0.25], swing_height: 0.08}
