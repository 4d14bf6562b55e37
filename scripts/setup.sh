#!/usr/bin/env bash
# Installs every Debian (bookworm) package interp needs to build, test and run.
# Idempotent: packages already present are left as they are. Run as root (or with sudo).
set -euo pipefail

packages=(
  # toolchain
  g++ cmake ninja-build pkg-config make clang libclang-rt-14-dev
  # numerics and search
  libeigen3-dev libopenblas-dev libhnswlib-dev
  # processes across cores and machines: mpirun -n N interp ...
  libopenmpi-dev openmpi-bin
  # model files and formats
  libsentencepiece-dev nlohmann-json3-dev libxxhash-dev libcli11-dev
  # tests
  doctest-dev python3-numpy
  # independent references: float64 torch for the vision towers, Pillow for the resize
  python3-torch python3-pil
  # simulation and rendering
  libmujoco-dev libqhull-dev libosmesa6-dev libgl-dev libglfw3-dev libimgui-dev libstb-dev
  fonts-dejavu-core xvfb xauth xdotool
  # reports: figures, HTML templates, and a browser to look at them
  libplplot-dev plplot-driver-cairo libkainjow-mustache-dev chromium
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
