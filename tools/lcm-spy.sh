#!/usr/bin/env bash
# Opens lcm-spy with stride's message types, on Java 17 (Debian's /usr/bin/lcm-spy passes -Xincgc,
# which Java 17 rejects). Extra arguments go to lcm-spy, e.g. `--lcm-url=udpm://239.255.76.67:7667?ttl=0`.
# Build first (tools/test.sh or tools/demo.sh) so build/share/stride_lcm_types.jar exists.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
jar="${STRIDE_BUILD_DIR:-$root/build}/share/stride_lcm_types.jar"
if [ ! -f "$jar" ]; then
  echo "lcm-spy.sh: $jar not found: build stride first (tools/test.sh or cmake --build build)" >&2
  exit 1
fi
for j in /usr/share/java/lcm.jar /usr/share/java/jchart2d.jar; do
  [ -f "$j" ] || { echo "lcm-spy.sh: $j missing: run tools/setup.sh" >&2; exit 1; }
done
exec java -Djava.net.preferIPv4Stack=true \
  -cp "/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$jar" lcm.spy.Spy "$@"
