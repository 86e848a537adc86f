# Walk (one foot at a time) 3 m forward on flat ground: the paper's 1 Hz, 3 s horizon.
name: flat_walk_3m
duration_s: 30
gait: walk
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
