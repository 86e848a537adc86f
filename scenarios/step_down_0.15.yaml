# Start on a 0.15 m platform and step down onto the ground 1.0 m ahead.
name: step_down_0.15
duration_s: 30
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.5, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [-1.0, 0.0, 0.075], size: [4.0, 4.0, 0.15], yaw_deg: 0}
