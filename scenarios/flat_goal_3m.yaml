# Trot 3 m forward on flat ground.
name: flat_goal_3m
duration_s: 15
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
