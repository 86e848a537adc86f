#!/usr/bin/env bash
# The real-time timing audit of issue #8: stride_sim free-running (SCHED_FIFO 70, as a robot's
# driver would be) and stride_onboard --gait trot
# on the steady clock (SCHED_FIFO, WBC pinned to one CPU, MPC to the other), lcm-logger recording
# everything, then stride_audit of the log. --hog adds a busy loop on the MPC's CPU (the core the
# WBC is not on). All LCM stays in a private network namespace. The robot trots straight ahead
# for the whole run (scenarios/realtime_audit.yaml: the goal is beyond 60 s of trotting), so the
# MPC plans a moving robot all along; --no-stop-at-goal keeps a shorter scenario trotting in place.
#
#   tools/audit/realtime_trot.sh [--hog] [--duration S] [--out DIR] [--build DIR] [--scenario FILE] [--no-pin-mpc]
#                                [--onboard-args "ARGS"]   (e.g. "--solver-csv /tmp/s.csv")
# (--no-pin-mpc: the MPC and perception threads are not pinned; the walking stack pins perception
# to the MPC's CPU, where it waits behind the MPC's solves.)
#
# Writes DIR/run.lcmlog, DIR/sim.json, DIR/onboard.json, DIR/audit/ (stride_audit's JSON and PNGs)
# and prints the WBC figures.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$root/build"
out="$root/reports/realtime_trot"
duration=60
hog=0
pin_mpc=1
onboard_args=""
scenario="$root/scenarios/realtime_audit.yaml"
while [ $# -gt 0 ]; do
  case "$1" in
    --hog) hog=1 ;;
    --duration) duration="$2"; shift ;;
    --out) out="$2"; shift ;;
    --build) build="$2"; shift ;;
    --scenario) scenario="$2"; shift ;;
    --no-pin-mpc) pin_mpc=0 ;;
    --onboard-args) onboard_args="$2"; shift ;;
    *) echo "realtime_trot.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$out"
out="$(cd "$out" && pwd)"
ncpu=$(nproc)
wbc_cpu=$((ncpu - 1))
other_cpu=0

exec unshare -n bash -c '
  set -euo pipefail
  build="$1"; out="$2"; duration="$3"; hog="$4"; scenario="$5"; wbc_cpu="$6"; other_cpu="$7"; pin_mpc="$9"; onboard_args="${10}"
  mpc_pin=()
  [ "$pin_mpc" = 1 ] && mpc_pin=(--mpc-cpu "$other_cpu")
  # The simulator stands in for the robot: on the WBC'"'"'s CPU (under the WBC'"'"'s priority) its depth
  # ray casting (tens of ms per frame at SCHED_FIFO 70) cannot preempt the MPC on the other one.
  sim_cpu="$wbc_cpu"
  ip link set lo up
  ip route add 224.0.0.0/4 dev lo
  url="udpm://239.255.76.67:7667?ttl=0"
  rm -f "$out/run.lcmlog"
  lcm-logger --lcm-url="$url" --quiet "$out/run.lcmlog" & logger=$!
  hog_pid=""
  if [ "$hog" = 1 ]; then
    taskset -c "$other_cpu" bash -c "while :; do :; done" & hog_pid=$!
  fi
  sleep 0.5
  "$build/bin/stride_onboard" --scenario "$scenario" --gait trot --mode realtime --duration 0 \
      --stream-end-timeout-s 0.5 --lcm-url "$url" --wbc-cpu "$wbc_cpu" "${mpc_pin[@]}" --no-stop-at-goal $onboard_args \
      > "$out/onboard.out" 2> "$out/onboard.err" & onboard=$!
  sleep 0.5
  taskset -c "$sim_cpu" "$build/bin/stride_sim" --scenario "$scenario" --mode realtime --duration "$duration" --lcm-url "$url" \
      --rt-priority 70 \
      > "$out/sim.out" 2> "$out/sim.err"
  wait $onboard || true
  [ -n "$hog_pid" ] && kill $hog_pid
  sleep 1
  kill -INT $logger; wait $logger || true
  tail -n 1 "$out/sim.out" > "$out/sim.json"
  tail -n 1 "$out/onboard.out" > "$out/onboard.json"
  "$build/bin/stride_audit" --log "$out/run.lcmlog" --out-dir "$out/audit" --threshold wbc.miss_rate=0.001 \
      > "$out/audit.out" || true
  python3 "$8" "$out"
' bash "$build" "$out" "$duration" "$hog" "$scenario" "$wbc_cpu" "$other_cpu" "$root/tools/audit/rt_figures.py" "$pin_mpc" "$onboard_args"
