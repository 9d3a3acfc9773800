#!/usr/bin/env bash
# Installs the Debian packages dloplan needs, if any is missing. Idempotent; takes well under
# a second when everything is there (it only asks dpkg).
set -euo pipefail

packages=(
  cmake g++ make ninja-build pkg-config python3  # Ninja: scripts/build.sh (Make is the fallback)
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (python/)
  clang libclang-rt-14-dev libomp-dev  # scripts/run_fuzz.sh (libFuzzer, OpenMP for clang)
  libeigen3-dev nlohmann-json3-dev libcli11-dev libfmt-dev
  libgtest-dev googletest libbenchmark-dev
  libcairo2-dev fonts-dejavu-core
  libopencv-dev libopencv-contrib-dev  # dloplan::perception, dloplan observe (ximgproc's thinning)
  libopenmpi-dev openmpi-bin  # mpirun -n K dloplan plan (docs/scaling.md); the build works without
  chromium
)
# The browser test (tests/browser/) runs on Node.js 18 or newer with npm. Debian's packages only
# where the commands are missing: a Node.js from elsewhere (e.g. NodeSource, which brings its own
# npm and conflicts with Debian's) is kept.
command -v node >/dev/null || packages+=(nodejs)
command -v npm >/dev/null || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup: installing ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
