# Stand and take a lateral push of 100 N for 0.2 s at t = 4 s (and a forward one at 7 s).
name: stand_push
duration_s: 10
gait: stand
start: {x: 0.0, y: 0.0, yaw_deg: 0}
pushes:
  - {at_s: 4.0, force_n: [0, 100, 0], duration_s: 0.2}
  - {at_s: 7.0, force_n: [80, 0, 0], duration_s: 0.2}
noise: {seed: 1}
