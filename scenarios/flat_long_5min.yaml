# 5.5 minutes of trotting on flat ground, the goal moved every 20 s (issue #5's endurance run).
name: flat_long_5min
duration_s: 330
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
waypoints:
  - {x: 1.0, y: 0.0, yaw_deg: 0, at_s: 20}
  - {x: 1.0, y: 0.8, yaw_deg: 90, at_s: 40}
  - {x: 0.2, y: 0.8, yaw_deg: 180, at_s: 60}
  - {x: 0.2, y: 0.0, yaw_deg: 90, at_s: 80}
  - {x: 1.2, y: 0.0, yaw_deg: 0, at_s: 100}
  - {x: 1.2, y: -0.8, yaw_deg: -90, at_s: 120}
  - {x: 0.4, y: -0.8, yaw_deg: -179, at_s: 140}
  - {x: 0.4, y: 0.0, yaw_deg: -90, at_s: 160}
  - {x: 1.4, y: 0.2, yaw_deg: 0, at_s: 180}
  - {x: 1.4, y: 1.0, yaw_deg: 90, at_s: 200}
  - {x: 0.6, y: 1.0, yaw_deg: 170, at_s: 220}
  - {x: 0.6, y: 0.2, yaw_deg: 90, at_s: 240}
  - {x: 1.6, y: 0.2, yaw_deg: 0, at_s: 260}
  - {x: 1.6, y: -0.6, yaw_deg: -90, at_s: 280}
  - {x: 0.8, y: -0.6, yaw_deg: -170, at_s: 300}
  - {x: 0.8, y: 0.0, yaw_deg: 0, at_s: 320}
noise: {seed: 3}
