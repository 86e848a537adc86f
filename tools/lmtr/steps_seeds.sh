#!/usr/bin/env bash
# LMTR on the paper's stair-step course (scenarios/stepping_course.yaml: 0.25-1 m apart, +-0.16 m,
# edges +-15 deg) over N course seeds in the physics simulator: success = no fall and the goal
# reached. Prints one line per seed and a JSON summary with the success rate.
#   tools/lmtr/steps_seeds.sh [N=10] [first seed=1] [extra stride_sil args...]
# Runs each stride_sil in a private network namespace (LCM stays on loopback). Slow: each run is
# 60 s of sim time in lockstep.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${STRIDE_BUILD_DIR:-$root/build}"
n="${1:-10}"; first="${2:-1}"; shift $(( $# > 2 ? 2 : $# )) || true
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
ok=0; runs=()
for ((s = first; s < first + n; ++s)); do
  sc="$work/steps_seed_$s.yaml"
  sed -e "s/seed: 7,/seed: $s,/" -e "s/^name: .*/name: stepping_course_seed_$s/" -e "s/^mpc_hz: .*/mpc_hz: 2.5/" \
    "$root/scenarios/stepping_course.yaml" > "$sc"
  out="$work/out_$s.txt"
  unshare -n bash -c "ip link set lo up; ip route add 224.0.0.0/4 dev lo; '$build/bin/stride_sil' --scenario '$sc' --gait lmtr --no-depth $*" \
    > "$out" 2>&1 || true
  line="$(grep '^{' "$out" | tail -1 || true)"
  res="$(/usr/bin/python3 -c '
import json, sys
try:
    j = json.loads(sys.argv[1])
except Exception:
    print("error 0 0 0"); sys.exit()
fell = j.get("fell", True); reached = j.get("reached_goal", False)
print("ok" if (reached and not fell) else "fail", int(fell), round(j.get("distance_m", 0.0), 2), j.get("fallbacks", -1))
' "$line")"
  read -r verdict fell dist fb <<< "$res"
  [[ "$verdict" == ok ]] && ok=$((ok + 1))
  echo "seed $s: $verdict (fell $fell, distance $dist m, fallbacks $fb)"
  runs+=("{\"seed\":$s,\"result\":\"$verdict\",\"fell\":$fell,\"distance_m\":$dist}")
done
echo "{\"case\":\"lmtr_stepping_course\",\"seeds\":$n,\"successes\":$ok,\"success_rate\":$(/usr/bin/python3 -c "print($ok/$n)"),\"runs\":[$(IFS=,; echo "${runs[*]}")]}"
