#!/usr/bin/env bash
# Installs the Debian packages safeflight needs, when any is missing.
# Idempotent: with everything present it only checks and returns. Runs
# `apt-get update` at most once per call. Used by `make run|test|bench`.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake pkg-config
  # libraries
  libeigen3-dev nlohmann-json3-dev libcpp-httplib-dev libpng-dev
  libopencv-dev liboctomap-dev libnlopt-cxx-dev libcurl4-openssl-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
sudo=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
