# Five steps of 0.10 m rise and 0.30 m run, then a 1.5 m landing.
name: stairs
duration_s: 40
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 3.2, y: 0.0, yaw_deg: 0}
terrain:
  - {type: stairs, start: [1.0, 0.0], yaw_deg: 0, step_run: 0.30, step_rise: 0.10, steps: 5, width: 2.0,
     top_length: 1.5}
