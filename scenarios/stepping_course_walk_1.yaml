# The walk over a 3 m stair-step course from the paper's distribution (seed 1; edges 0.25-1 m
# apart, height changes -0.16..0.16 m, edge yaw -15..15 deg), the goal 3.6 m ahead on the course.
name: stepping_course_walk_1
duration_s: 45
gait: walk
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.6, y: 0.0, yaw_deg: 0}
terrain:
  - {type: stepping_course, seed: 1, start_x: 1.0, length: 3.0, width: 3.0,
     spacing: [0.25, 1.0], height: [-0.16, 0.16], yaw_deg: [-15, 15]}
noise: {seed: 1}
