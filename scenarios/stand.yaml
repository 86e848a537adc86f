# Stand still on flat ground: the controller holds the nominal stance.
name: stand
duration_s: 10
gait: stand
start: {x: 0.0, y: 0.0, yaw_deg: 0}
