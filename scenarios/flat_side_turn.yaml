# Trot to a goal 1 m to the left, turned by 90 degrees.
name: flat_side_turn
duration_s: 15
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.0, y: 1.0, yaw_deg: 90}
noise: {seed: 1}
