# Random stair-steps from the paper's distribution (0.25-1 m apart, +-0.16 m, edges +-15 deg).
name: stepping_course
duration_s: 60
gait: lmtr
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 6.0, y: 0.0, yaw_deg: 0}
terrain:
  - {type: stepping_course, seed: 7, start_x: 1.0, length: 6.0, width: 3.0,
     spacing: [0.25, 1.0], height: [-0.16, 0.16], yaw_deg: [-15, 15]}
noise: {seed: 1}
