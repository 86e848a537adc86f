# The real-time timing audit's run (tools/audit/realtime_trot.sh): trot straight ahead for the
# whole minute, the goal farther than 60 s of trotting, so the MPC plans a moving robot all along.
name: realtime_audit
duration_s: 60
gait: trot
mpc_hz: 10
start: {x: 0.0, y: 0.0, yaw_deg: 0}
goal: {x: 30.0, y: 0.0, yaw_deg: 0}
noise: {seed: 1}
