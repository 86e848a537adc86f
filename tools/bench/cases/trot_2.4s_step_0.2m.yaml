# A 2.4 s trot towards a 0.2 m step up whose edge is 0.6 m ahead: the front feet climb it with
# their one swing of the horizon (0.6 s), the hind feet stay below; the base rises and pitches.
name: trot_2.4s_step_0.2m
horizon_s: 2.4
max_iterations: 200
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.45, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [1.6, 0.0, 0.1], size: [2.0, 2.0, 0.2], yaw_deg: 0}
gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.25, 0.5, 0.5, 0.25], swing_height: 0.1}
