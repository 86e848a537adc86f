# Fault matrix: trot 2 m with every command taking effect 20 ms late.
name: faults_trot_command_delay
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
faults:
  command_delay_ms: 20
