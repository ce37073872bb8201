#!/usr/bin/env bash
# The test command: installs the system libraries that the optional solver backends load
# at run time (Ipopt and NLopt; brace builds without them), then builds once in release
# mode and runs every test of the workspace with those backends required: with
# BRACE_REQUIRE_BACKENDS=1 a missing Ipopt or NLopt is a test failure, not a skip.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
dpkg -s coinor-libipopt-dev >/dev/null 2>&1 || need+=(coinor-libipopt-dev)
dpkg -s libnlopt-dev >/dev/null 2>&1 || need+=(libnlopt-dev)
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

export BRACE_REQUIRE_BACKENDS=1
cargo test --release --workspace "$@"
