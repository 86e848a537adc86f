# A 0.20 m step up onto a 3 m plateau 1.0 m ahead, the goal 2 m onto it (issue #6's 0.20 m step,
# up, with the goal's footholds far from the plateau's far edge).
name: step_up_0.20_plateau
duration_s: 30
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [2.5, 0.0, 0.10], size: [3.0, 4.0, 0.20], yaw_deg: 0}
