#!/usr/bin/env bash
# The test command: installs the system libraries the optional backends link
# (Ipopt, and cmake for the bundled NLopt), then builds once in release mode and runs
# every test of the workspace with those backends enabled.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
dpkg -s coinor-libipopt-dev >/dev/null 2>&1 || need+=(coinor-libipopt-dev)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
command -v cmake >/dev/null 2>&1 || need+=(cmake)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "installing system packages: ${need[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "error: missing system packages: ${need[*]}" >&2
    echo "       install them with: sudo apt-get install ${need[*]}" >&2
    exit 1
  fi
fi

cargo test --release --workspace --features brace-tests/ipopt,brace-tests/nlopt "$@"
