# Trot onto a 0.10 m box whose edge is 0.6 m ahead: the front feet step up, the hind feet stay
# on the ground; footholds keep away from the edge through the terrain cost.
name: trot_step_up_box
horizon_s: 1.2
max_iterations: 150
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 0.4, y: 0.0, yaw_deg: 0}
terrain:
  - {type: box, center: [1.3, 0.0, 0.05], size: [1.4, 2.0, 0.10], yaw_deg: 0}
gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.25, 0.5, 0.5, 0.25], swing_height: 0.12}
