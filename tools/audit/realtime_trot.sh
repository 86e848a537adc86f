#!/usr/bin/env bash
# The real-time timing audit of issue #8: stride_sim free-running (SCHED_FIFO 70, as a robot's
# driver would be) and stride_onboard --gait trot
# on the steady clock (SCHED_FIFO, WBC pinned to one CPU, MPC to the other), stride_record recording
# everything, then stride_audit of the log. --hog adds a busy loop on the MPC's CPU (the core the
# WBC is not on). All LCM stays in a private network namespace. The robot trots straight ahead
# for the whole run (scenarios/realtime_audit.yaml: the goal is beyond 60 s of trotting), so the
# MPC plans a moving robot all along; --no-stop-at-goal keeps a shorter scenario trotting in place.
#
#   tools/audit/realtime_trot.sh [--hog] [--duration S] [--out DIR] [--build DIR] [--scenario FILE] [--no-pin-mpc]
#                                [--onboard-args "ARGS"]   (e.g. "--solver-csv /tmp/s.csv") [--shield]
# (--shield: for the run, every other task on the machine and every movable IRQ and the unbound workqueues are moved off the
# WBC's CPU, and put back afterwards, like isolcpus on a robot's computer. The kernel here is
# PREEMPT_NONE: another task in a system call or page fault on the WBC's CPU delays its wake-up
# until it leaves the kernel, milliseconds at worst.)
# (--no-pin-mpc: the MPC and perception threads are not pinned; the walking stack pins perception
# to the MPC's CPU, where it waits behind the MPC's solves.)
#
# Writes DIR/run.lcmlog (DIR/record.json: what was recorded), DIR/sim.json, DIR/onboard.json, DIR/audit/ (stride_audit's JSON and PNGs)
# and prints the WBC figures.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$root/build"
out="$root/reports/realtime_trot"
duration=60
hog=0
pin_mpc=1
shield=0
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
    --shield) shield=1 ;;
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

shield_saved=""
unshield() {
  [ -n "$shield_saved" ] || return 0
  while read -r kind id list; do
    if [ "$kind" = task ]; then taskset -pc "$list" "$id" > /dev/null 2>&1 || true
    elif [ "$kind" = workqueue ]; then echo "$list" > "$id" 2> /dev/null || true
    else echo "$list" > "/proc/irq/$id/smp_affinity_list" 2> /dev/null || true; fi
  done < "$shield_saved"
  rm -f "$shield_saved"
  shield_saved=""
}
if [ "$shield" = 1 ]; then
  shield_saved="$(mktemp)"
  trap unshield EXIT
  moved=0
  for t in /proc/[0-9]*/task/[0-9]*; do
    tid="${t##*/}"
    list="$(taskset -pc "$tid" 2> /dev/null | sed 's/.*: //')" || continue
    [ -n "$list" ] && [ "$list" != "$other_cpu" ] || continue
    if taskset -pc "$other_cpu" "$tid" > /dev/null 2>&1; then echo "task $tid $list" >> "$shield_saved"; moved=$((moved + 1)); fi
  done
  irqs=0
  for f in /proc/irq/[0-9]*/smp_affinity_list; do
    irq="$(basename "$(dirname "$f")")"
    list="$(cat "$f" 2> /dev/null)" || continue
    if echo "$other_cpu" > "$f" 2> /dev/null; then echo "irq $irq $list" >> "$shield_saved"; irqs=$((irqs + 1)); fi
  done
  # Unbound kworkers (log writeback among them) follow the workqueue mask, not taskset.
  wq=0
  for f in /sys/devices/virtual/workqueue/cpumask /sys/devices/virtual/workqueue/writeback/cpumask; do
    [ -w "$f" ] || continue
    mask="$(cat "$f" 2> /dev/null)" || continue
    if printf '%x' $((1 << other_cpu)) > "$f" 2> /dev/null; then echo "workqueue $f $mask" >> "$shield_saved"; wq=$((wq + 1)); fi
  done
  echo "realtime_trot.sh: shield: $moved tasks, $irqs IRQs and $wq workqueue masks moved off cpu $wbc_cpu for the run" >&2
fi

unshare -n bash -c '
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
  # The recorder is measurement apparatus: on the other CPU, off the WBC'"'"'s, at SCHED_FIFO 61, just
  # above the MPC: below it, it waited out each solve and its LCM receive buffer overflowed (4-7
  # states lost every 100 ms); its own work is small.
  # stride_record, not lcm-logger: no 30-message queue to overflow when its handler stalls.
  taskset -c "$other_cpu" chrt -f 61 "$build/bin/stride_record" --lcm-url "$url&recv_buf_size=4194304" --force \
      --out "$out/run.lcmlog" > "$out/record.json" & logger=$!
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
