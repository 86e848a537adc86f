# Trot on flat ground with both depth cameras silent for 2 s (3-5 s): the perception keeps the
# last map, aged, and the MPC goes on planning on it (test_perceptive).
name: flat_depth_dropout
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
faults:
  depth_dropouts: [{start_s: 3.0, duration_s: 2.0}]
