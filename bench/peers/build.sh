#!/usr/bin/env bash
# Build the OMPL peer driver (bench/peers/build/rksp_ompl_peer) against Debian's OMPL.
#
#   bash bench/peers/build.sh            # installs the packages if missing (root), builds
#
# Installs libompl-dev (OMPL 1.5, with Boost, Eigen, ODE) and the Boost libraries OMPL's
# CMake file links (serialization, filesystem, system), plus cmake and g++, when any is
# missing and we are root; then configures and builds with CMake.  Idempotent: a second
# run only rebuilds what changed.  On a fresh Debian 12 machine: about 15 s of apt and
# 25 s of compiling on 2 cores.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
packages=(libompl-dev libboost-serialization-dev libboost-filesystem-dev
          libboost-system-dev cmake g++ make)

missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" \
        || missing+=("$p")
done
if ((${#missing[@]})); then
    if [[ $(id -u) -ne 0 ]]; then
        echo "build.sh: missing packages ${missing[*]}; install them as root:" >&2
        echo "  apt-get install -y --no-install-recommends ${missing[*]}" >&2
        exit 1
    fi
    echo "build.sh: installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi

cmake -S "$here" -B "$here/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$here/build" -j "$(nproc)"
echo "build.sh: built $here/build/rksp_ompl_peer"
