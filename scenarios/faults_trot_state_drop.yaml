# Fault matrix: trot 2 m with 5% of the robot states never reaching the runtime.
name: faults_trot_state_drop
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
faults:
  state_drop: 0.05
