# Fault matrix: trot 2 m with three MPC cycles in a row failing from 4 s (the previous plan is kept).
name: faults_trot_solver_failures
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
faults:
  solver_failures: [{start_s: 4.0, cycles: 3}]
