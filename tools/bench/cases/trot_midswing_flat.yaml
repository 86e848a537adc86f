# A trot caught with LF and RH halfway through their swing at t0: those swings stay fixed and
# the next stance-swing-stance is optimized; RF and LH are halfway through their stance.
name: trot_midswing_flat
horizon_s: 1.2
max_iterations: 100
start: {x: 0.0, y: 0.0, yaw_deg: 0}
base: {linear_velocity: [0.2, 0.0, 0.0]}
feet:
  LF: {phase: swing, time_in_phase: 0.15, swing_duration: 0.3, position: [0.34, 0.167, 0.09],
       velocity: [0.4, 0.0, 0.0], touchdown_xy: [0.42, 0.167]}
  RH: {phase: swing, time_in_phase: 0.15, swing_duration: 0.3, position: [-0.38, -0.167, 0.09],
       velocity: [0.4, 0.0, 0.0], touchdown_xy: [-0.30, -0.167]}
  RF: {phase: stance, time_in_phase: 0.15}
  LH: {phase: stance, time_in_phase: 0.15}
goal: {x: 0.4, y: 0.0, yaw_deg: 0}
gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.375, 0.125, 0.125, 0.375], swing_height: 0.08}
