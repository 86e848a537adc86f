# Fault matrix: trot 2 m perceiving the flat ground 5 cm higher than it is (paper Fig. 10).
name: faults_trot_terrain_offset
duration_s: 10
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 2.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
faults:
  terrain_offset_m: 0.05
