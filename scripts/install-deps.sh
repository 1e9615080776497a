#!/usr/bin/env bash
# Installs what safeflight needs, when any of it is missing: Debian packages
# (apt), and the browser tests' one npm package (playwright-core, which drives
# Debian's Chromium; it never downloads a browser). Idempotent: with everything
# present it only checks and returns. Runs `apt-get update` at most once per
# call. Used by `make run|test|bench`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)

packages=(
  # toolchain
  build-essential cmake pkg-config clang-format
  # libraries
  libeigen3-dev nlohmann-json3-dev libcpp-httplib-dev libpng-dev
  libopencv-dev liboctomap-dev libnlopt-cxx-dev libcurl4-openssl-dev libsqlite3-dev
  # offline speech recognition, and speech synthesis for its tests
  libpocketsphinx-dev libsphinxbase-dev pocketsphinx-en-us espeak-ng
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # fuzzing (libFuzzer) and the sanitizer build
  clang libclang-rt-14-dev
  # browser tests: Debian's Chromium, driven by Playwright
  chromium
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done
# Node.js and npm for the browser tests: the machine's own when it has them,
# else Debian's.
if ! command -v node >/dev/null; then missing+=(nodejs); fi
if ! command -v npm >/dev/null; then missing+=(npm); fi

if ((${#missing[@]} > 0)); then
  echo "install-deps: installing ${missing[*]}" >&2
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install ${missing[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The browser tests' npm package, as pinned in tests/web/package-lock.json.
web="$root/tests/web"
if [[ ! -f "$web/node_modules/playwright-core/package.json" ||
      "$web/package-lock.json" -nt "$web/node_modules/.package-lock.json" ]]; then
  echo "install-deps: npm ci in tests/web (playwright-core)" >&2
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
fi
