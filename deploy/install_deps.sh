#!/usr/bin/env bash
# The one list of Debian 12 packages rackscan builds, tests and runs with.
# Idempotent and non-interactive: installs only what is missing, runs `apt-get update` at most once,
# works as root and uses sudo otherwise. The Dockerfiles in deploy/ call this same script.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  # RPC and contracts
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
  # foundation libraries
  libabsl-dev libspdlog-dev libfmt-dev libeigen3-dev libsqlite3-dev sqlite3 libcpp-httplib-dev
  nlohmann-json3-dev zlib1g-dev libssl-dev
  # perception and geometry
  libopencv-dev libpcl-dev
  # learning (detector and navigation policy)
  libtorch-dev
  # speech
  libpocketsphinx-dev libsphinxbase-dev pocketsphinx pocketsphinx-en-us espeak-ng sox
  # speech: acoustic adaptation tool only (services/speech_intent/adapt)
  sphinxtrain sphinxbase-utils
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev python3 python3-onnx python3-numpy python3-yaml
)

if [ "$(id -u)" -eq 0 ]; then
  SUDO=()
else
  SUDO=(sudo)
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} Debian packages present"
else
  echo "install_deps: installing ${#missing[@]} missing packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${SUDO[@]}" apt-get update -q
  "${SUDO[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# buf (proto lint) from the npm registry, pinned by deploy/package-lock.json, into deploy/node_modules.
# Optional: without npm the lint test is simply not registered.
deploy_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ "${RACKSCAN_SKIP_NPM:-0}" != 1 ] && command -v npm >/dev/null 2>&1 && [ ! -x "$deploy_dir/node_modules/.bin/buf" ]; then
  (cd "$deploy_dir" && npm ci --no-audit --no-fund --loglevel=error) || echo "install_deps: npm ci failed; proto lint disabled"
elif [ "${RACKSCAN_SKIP_NPM:-0}" != 1 ] && ! command -v npm >/dev/null 2>&1; then
  echo "install_deps: no npm on this machine; buf is not installed and the proto lint test is not registered"
fi
