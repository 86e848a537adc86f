# Walk (one foot at a time) 3 m forward on flat ground with the walk preset's 3 s horizon and
# 0.1 m/s segment limit, replanned at 10 Hz: at the paper's 1 Hz the walk falls (the 1 s-ahead
# prediction drifts and the refinements are rejected); at 10 Hz it reaches the goal at ~28.6 s.
name: flat_walk_3m
duration_s: 34
gait: walk
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
