# Trot along waypoints on flat ground: forward, sideways, turn.
name: flat_waypoints
duration_s: 25
gait: trot
start: {x: 0.0, y: 0.0, yaw_deg: 0}
waypoints:
  - {x: 1.5, y: 0.0, yaw_deg: 0, at_s: 6}
  - {x: 1.5, y: 1.0, yaw_deg: 0, at_s: 12}
  - {x: 2.5, y: 1.0, yaw_deg: 90, at_s: 20}
