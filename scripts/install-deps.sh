#!/usr/bin/env bash
# Installs every Debian package the project needs. Idempotent: only missing packages are fetched.
set -euo pipefail
pkgs=(
  build-essential cmake pkg-config git
  libeigen3-dev libbullet-dev libsimbody-dev libassimp-dev liburdfdom-dev libtinyxml-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libopenmpi-dev openmpi-bin gnuplot-nox
  slurm-wlm munge  # the Slurm sweep test starts its own single-node cluster (tests/framework/sweep/slurm)
  python3-dev python3-numpy pybind11-dev
  ffmpeg  # aacher render: encodes the frames as GIF or MP4
  clang-14 libclang-rt-14-dev  # the libFuzzer targets of tests/fuzz
  libmujoco-dev  # plugins/mujoco_fetch: Gymnasium-Robotics' own Fetch models, the reference for the Bullet tasks
  dpkg-dev file  # cpack -G DEB: dpkg-shlibdeps names the .deb's dependencies, CPack finds the ELF files with file
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
