#!/usr/bin/env bash
# Installs the Debian 12 packages amppi needs to build, test, run its examples and plot.
# Called by scripts/run_examples.sh and scripts/run_tests.sh; does nothing when all are there.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev
  libbullet-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  nlohmann-json3-dev
  python3 python3-matplotlib
  doxygen
  nodejs npm chromium fonts-dejavu-core
)

missing=()
for p in "${packages[@]}"; do
  # npm counts as there when a nodejs that bundles it (e.g. NodeSource's) provides the command:
  # Debian's npm package conflicts with such a nodejs.
  if [ "$p" = npm ] && command -v npm >/dev/null; then
    continue
  fi
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -ne 0 ]; then
  echo "amppi: installing missing Debian packages: ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then
    sudo_cmd=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# three.js for the replay viewer, into viewer/node_modules from the lockfile (its postinstall
# bundles it into viewer/dist/three-bundle.js, which scripts/replay.py inlines into each page).
viewer="$(dirname "$0")/../viewer"
if [ ! -d "$viewer/node_modules/three" ]; then
  echo "amppi: installing the viewer's npm packages (three.js, esbuild) in viewer/"
  (cd "$viewer" && npm ci --no-audit --no-fund)
fi
