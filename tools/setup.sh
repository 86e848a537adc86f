#!/usr/bin/env bash
# Idempotent setup: installs the Debian packages stride needs that are missing (none when all
# are present) and ProxSuite's C++ headers from the `proxsuite` wheel into .deps/ (project-local).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev coinor-libipopt-dev libsuitesparse-dev
  liblcm-dev liblcm-bin liblcm-java libglib2.0-dev
  libmujoco-dev libqhull-dev libgl-dev libopengl-dev
  libegl-dev libegl-mesa0 libgl1-mesa-dri libosmesa6-dev
  liburdfdom-dev libgtest-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  libyaml-cpp-dev nlohmann-json3-dev libcereal-dev libsimde-dev
  libjchart2d-java default-jdk-headless
  python3-matplotlib python3-numpy python3-yaml python3-torch
  iproute2 util-linux xvfb imagemagick
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} Debian packages present"
fi

proxsuite_version=0.8.0
prefix="$root/.deps/proxsuite"
stamp="$prefix/.version"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$proxsuite_version" ] \
   && [ -f "$prefix/include/proxsuite/proxqp/dense/dense.hpp" ]; then
  echo "setup: ProxSuite $proxsuite_version headers present in $prefix"
else
  echo "setup: fetching ProxSuite $proxsuite_version headers (proxsuite wheel) into $prefix"
  tmp="$(mktemp -d)"
  trap 'rm -rf "$tmp"' EXIT
  python3 -m pip download --quiet --no-deps --only-binary=:all: \
    "proxsuite==$proxsuite_version" -d "$tmp"
  python3 - "$tmp" "$prefix" <<'PY'
import sys, zipfile, glob, os, shutil
tmp, prefix = sys.argv[1], sys.argv[2]
wheel = glob.glob(os.path.join(tmp, "proxsuite-*.whl"))[0]
shutil.rmtree(prefix, ignore_errors=True)
os.makedirs(prefix)
with zipfile.ZipFile(wheel) as z:
    for name in z.namelist():
        if name.startswith("cmeel.prefix/include/") and not name.endswith("/"):
            out = os.path.join(prefix, name[len("cmeel.prefix/"):])
            os.makedirs(os.path.dirname(out), exist_ok=True)
            with open(out, "wb") as f:
                f.write(z.read(name))
        if name.endswith("licenses/LICENSE"):
            with open(os.path.join(prefix, "LICENSE"), "wb") as f:
                f.write(z.read(name))
PY
  echo "$proxsuite_version" > "$stamp"
fi
