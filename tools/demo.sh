#!/usr/bin/env bash
# The main job, in one command: install what is missing, build (Release), and run the default
# scenario: ANYmal C trots to a goal 3 m ahead in MuJoCo, planned online by the receding-horizon
# MPC (heuristic initializer) and tracked by the 400 Hz whole-body controller, simulator and
# onboard runtime as two processes over LCM in lockstep. Prints the summary and writes the
# report folder: report.json, the LCM log, planned-vs-executed and tracking-error plots (paper
# Fig. 9), solver convergence per cycle (Fig. 6) and rendered frames.
# Options: STRIDE_DEMO_SCENARIO=FILE STRIDE_DEMO_GAIT=walk|trot STRIDE_REPORT_DIR=DIR
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${STRIDE_BUILD_DIR:-$root/build}"
report="${STRIDE_REPORT_DIR:-$root/reports/demo}"
scenario="${STRIDE_DEMO_SCENARIO:-$root/scenarios/flat_goal_3m.yaml}"
gait="${STRIDE_DEMO_GAIT:-trot}"

bash tools/setup.sh
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$(nproc)"
rm -rf "$report"
mkdir -p "$report"

echo "== robot description =="
"$build/bin/stride_robot_info" | tee "$report/robot.json"

echo "== $gait: $(basename "$scenario") (lockstep simulation in the loop; about a minute) =="
sil=("$build/bin/stride_sil" --scenario "$scenario" --gait "$gait" --no-depth --artifacts "$report"
     --frames "$report/frames" --report "$report/report.json" --log "$report/run.lcmlog")
# LCM uses TTL 0 (host only); as root the run also gets a private network namespace.
if [ "$(id -u)" -eq 0 ] && unshare -n true 2>/dev/null; then
  unshare -n bash -c 'ip link set lo up; ip route add 224.0.0.0/4 dev lo; exec "$@"' _ "${sil[@]}" > "$report/sil.out"
else
  "${sil[@]}" > "$report/sil.out"
fi
/usr/bin/python3 tools/report/plot_run.py "$report"
mkdir -p "$report/timing"
"$build/bin/stride_audit" --log "$report/run.lcmlog" --out-dir "$report/timing" --threshold wbc.miss_rate=1 \
  > "$report/timing/audit_stdout.json" 2>/dev/null || true

/usr/bin/python3 - "$report/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
keys = ["scenario", "gait", "reached_goal", "fell", "distance_m", "mean_speed_mps", "max_speed_mps",
        "base_pos_rmse_m", "base_rot_rmse_deg", "replans", "fallbacks", "solve_ms", "iterations", "wbc_ms",
        "real_time_factor", "trajectory_digest"]
print("== summary ==")
for k in keys:
    print("  %-18s %s" % (k, r.get(k)))
PY
echo "demo: report written to $report"
