# Start on a 0.20 m platform and step down onto the ground 1.0 m ahead (issue #6's 0.20 m step,
# down).
name: step_down_0.20
duration_s: 30
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.5, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [-1.0, 0.0, 0.10], size: [4.0, 4.0, 0.20], yaw_deg: 0}
