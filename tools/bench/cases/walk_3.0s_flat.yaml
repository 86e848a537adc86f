# A walk over the paper's 3 s horizon: one swing per foot, order LH LF RH RF.
name: walk_3.0s_flat
horizon_s: 3.0
max_iterations: 150
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.3, y: 0.0, yaw_deg: 0}
gait: {duty_factor: 0.75, cycle_factor: 0.3333333, offsets: [0.3, 0.7, 0.1, 0.5], swing_height: 0.08}
