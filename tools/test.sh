#!/usr/bin/env bash
# The one test command: install what is missing, configure (Release), build, and run every test
# with ctest inside a private network namespace whose loopback carries LCM multicast, so no test
# traffic leaves this machine. Extra arguments go to ctest (e.g. `tools/test.sh -L unit`).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${STRIDE_BUILD_DIR:-$root/build}"
jobs="${STRIDE_JOBS:-$(nproc)}"

bash tools/setup.sh
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$jobs"

# ctest runs as root in CI; unshare -n needs CAP_SYS_ADMIN. Without it we refuse rather than
# let LCM multicast reach a real network.
exec unshare -n bash -c '
  set -e
  ip link set lo up
  ip route add 224.0.0.0/4 dev lo
  cd "$0"
  ctest --output-on-failure --no-tests=error -j "$1" "${@:2}"
' "$build" "$jobs" "$@"
