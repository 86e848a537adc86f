# Fault matrix: trot 2 m and take a lateral push of 150 N for 0.2 s at 5 s.
name: faults_trot_push
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
pushes:
  - {at_s: 5.0, force_n: [0, 150, 0], duration_s: 0.2}
