# Walk (one foot at a time, the walk preset's 3 s horizon, replanned at 10 Hz) to a goal 1 m to
# the left, turned by 90 degrees (lockstep: reached at 13.8-15.8 s with no fallback, then it
# stands there).
name: flat_walk_side_turn
duration_s: 20
gait: walk
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.0, y: 1.0, yaw_deg: 90}
noise: {seed: 1}
