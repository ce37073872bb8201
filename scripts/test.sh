#!/usr/bin/env bash
# The test command: installs the system libraries that the optional backends load at run
# time (Ipopt and NLopt for solving, MuJoCo for simulating; brace builds without them) and
# the browser that the replay test opens pages in (Chromium), then builds once in release
# mode and runs every test of the workspace with those backends required: with
# BRACE_REQUIRE_BACKENDS=1 a missing Ipopt, NLopt, MuJoCo or Chromium is a test failure,
# not a skip.
# Arguments go to `cargo test` (e.g. `-p brace-dsl --test robot_golden`).
#
# Then it shows that the tests need nothing outside the repository (a clone has nothing
# beside it, while a developer's or CI's checkout may):
#   1. scripts/check_paths.sh, before the build: no test, bench, script or source file
#      names a path out of the repository;
#   2. after the tests, the same tests once more from a copy of the repository in an empty
#      temporary folder (the files git would commit, uncommitted changes included). The
#      copy shares the build folder, so dependencies are not built again, but the
#      workspace crates are compiled from the copy: the paths the tests read are fixed at
#      compile time (env!("CARGO_MANIFEST_DIR")), so reusing the original's binaries would
#      prove nothing. So that the two builds of the workspace crates do not overwrite each
#      other, the copy builds them without debug info (a different profile, hence other
#      file names); a test (tests/src/lib.rs) checks that the binaries came from the copy.
# BRACE_TEST_NO_COPY=1 leaves out the run from a copy; the inner run has
# BRACE_TEST_IN_COPY set to the copy's folder and does neither check.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

in_copy=${BRACE_TEST_IN_COPY:-}
if [ -z "$in_copy" ]; then
  bash scripts/check_paths.sh
fi

need=()
dpkg -s coinor-libipopt-dev >/dev/null 2>&1 || need+=(coinor-libipopt-dev)
dpkg -s libnlopt-dev >/dev/null 2>&1 || need+=(libnlopt-dev)
# Headless Chromium opens the pages of `brace view` (dsl/tests/view.rs).
dpkg -s chromium >/dev/null 2>&1 || need+=(chromium)
dpkg -s libmujoco-dev >/dev/null 2>&1 || need+=(libmujoco-dev)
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
start=$SECONDS
cargo test --release --workspace "$@"
echo "the tests passed (${in_copy:+in the copy, }$((SECONDS - start)) s, building included)"

if [ -n "$in_copy" ]; then
  exit 0
fi
if [ -n "${BRACE_TEST_NO_COPY:-}" ]; then
  echo "BRACE_TEST_NO_COPY is set: the run from a copy of the repository is left out"
  exit 0
fi
if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "error: not a git work tree, so the files of a copy are unknown (BRACE_TEST_NO_COPY=1 skips the copy)" >&2
  exit 1
fi

# The build folder the run above used (CARGO_TARGET_DIR, a cargo config, or ./target).
target=$(cargo metadata --no-deps --format-version 1 | grep -oE '"target_directory":"[^"]*"' | cut -d'"' -f4)
# The workspace's packages: the copy builds them with another profile.
profile=()
for package in $(cargo tree --workspace --depth 0 --prefix none --edges normal | awk 'NF { print $1 }'); do
  profile+=(--config "profile.release.package.$package.debug=\"none\"")
done
# Arguments before `--` (the part that chooses what to build).
build_args=()
for arg in "$@"; do
  [ "$arg" = -- ] && break
  build_args+=("$arg")
done

copy=$(mktemp -d "${TMPDIR:-/tmp}/brace-copy.XXXXXX")
cleanup() {
  rm -rf "$copy"
  # target/release/brace is a link to the last build of the binary; point it back at the
  # original's (the copy's looks for the std-lib in the deleted copy). Nothing compiles.
  cargo test --release --workspace --no-run --quiet "${build_args[@]}" >/dev/null 2>&1 || true
}
trap cleanup EXIT

# Fresh modification times (tar -m), so that cargo does not take a previous copy's build
# as up to date.
git ls-files -co --exclude-standard -z |
  while IFS= read -r -d '' f; do
    if [ -e "$f" ] || [ -L "$f" ]; then printf '%s\0' "$f"; fi
  done |
  tar --null -T - -cf - | tar -xmf - -C "$copy"

echo
echo "running the tests again from a copy of the repository in $copy (build folder $target)"
start=$SECONDS
(cd "$copy" && CARGO_TARGET_DIR=$target BRACE_TEST_IN_COPY=$copy bash scripts/test.sh "${profile[@]}" "$@") || {
  echo "error: the tests fail in a copy of the repository but pass in $root:" >&2
  echo "       something they read is outside the repository (or not known to git)" >&2
  exit 1
}
echo "the copy of the repository passed too ($((SECONDS - start)) s, compiling included)"
