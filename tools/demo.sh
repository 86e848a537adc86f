#!/usr/bin/env bash
# The main job, in one command: install what is missing, build (Release), then run what stride
# can do so far and write a report folder. Today: load the robot description and print its
# figures and a kinematics check. Later stages (walking in simulation) extend this script.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${STRIDE_BUILD_DIR:-$root/build}"
report="${STRIDE_REPORT_DIR:-$root/reports/demo}"

bash tools/setup.sh
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$(nproc)"
mkdir -p "$report"

echo "== robot description =="
"$build/bin/stride_robot_info" | tee "$report/robot.json"
echo "demo: report written to $report"
