# One 0.20 m step up, 1.0 m ahead (the DESIGN.md example).
name: step_up_0.20
duration_s: 30
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [2.0, 0.0, 0.10], size: [2.0, 4.0, 0.20], yaw_deg: 0}
