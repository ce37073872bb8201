#!/usr/bin/env bash
# Static check that the repository reads nothing outside itself: a clone has no folder
# beside it, so a test, bench, script or source file that points out of the repository
# works only on machines that happen to have one (CI does). Fails, naming file:line, on
#   1. a mention of the project's shared reference folder (the data the tests need are
#      in tests/data/ and std-lib/);
#   2. a relative path in a string literal of a .rs file that climbs above the repository
#      root (from the crate root for paths joined to CARGO_MANIFEST_DIR or read at run
#      time, from the file's folder for include_str!, include_bytes! and #[path]);
#   3. a relative path in a shell script, .ci/ file or Cargo.toml that climbs above the
#      root from the file's folder;
#   4. a tracked symbolic link whose target is outside the repository.
# Run by scripts/test.sh; needs git (it checks the files git would commit).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "check_paths: not a git work tree, nothing checked" >&2
  exit 0
fi

found=0
report() { # FILE LINE WHAT
  echo "$1:$2: $3" >&2
  found=1
}

# inside_repo DIR PATH: succeeds if PATH, taken relative to DIR (a folder given relative
# to the repository root, "." for the root), stays inside the repository.
inside_repo() {
  local -a stack=() parts=()
  local p
  [ "$1" != . ] && IFS=/ read -ra stack <<<"$1"
  IFS=/ read -ra parts <<<"$2"
  for p in "${parts[@]}"; do
    case $p in
      '' | .) ;;
      ..)
        [ ${#stack[@]} -gt 0 ] || return 1
        unset 'stack[-1]'
        ;;
      *) stack+=("$p") ;;
    esac
  done
}

# Targets that live outside their package's folder (e.g. examples/embed.rs, named by a
# `path = "..."` key of dsl/Cargo.toml): file -> the folder of that manifest.
declare -A owner=()
while IFS= read -r manifest; do
  while IFS= read -r p; do
    owner[$(realpath -m --relative-to=. "$(dirname "$manifest")/$p")]=$(dirname "$manifest")
  done < <(sed -nE 's/^[[:space:]]*path[[:space:]]*=[[:space:]]*"([^"]*)".*/\1/p' "$manifest")
done < <(git ls-files -co --exclude-standard -- '*Cargo.toml')

# The folder of the package that builds FILE (relative to the root): the manifest that
# names it, else the nearest Cargo.toml above it.
crate_dir() {
  local d
  if [ -n "${owner[$1]:-}" ]; then
    echo "${owner[$1]}"
    return
  fi
  d=$(dirname "$1")
  while [ "$d" != . ] && [ ! -f "$d/Cargo.toml" ]; do d=$(dirname "$d"); done
  echo "$d"
}

# 1. The shared reference folder, by name. (The patterns are written so that they do not
# match themselves.)
while IFS= read -r hit; do
  report "${hit%%:*}" "$(cut -d: -f2 <<<"$hit")" "names the shared folder outside the repository: $(cut -d: -f3- <<<"$hit" | sed 's/^[[:space:]]*//')"
done < <(git grep --untracked -nIE -e '\.\.[/\\]shared\b' -e '\bshared/(models|kkt|hostile-inputs|reference)\b' -- . || true)

# 2. Relative paths in Rust string literals.
while IFS= read -r hit; do
  file=${hit%%:*}
  rest=${hit#*:}
  line=${rest%%:*}
  text=${rest#*:}
  prev=""
  [ "$line" -gt 1 ] && prev=$(sed -n "$((line - 1))p" "$file")
  if grep -qE 'include_(str|bytes)!|#\[path' <<<"$prev$text"; then
    base=$(dirname "$file")
  else
    base=$(crate_dir "$file")
  fi
  while IFS= read -r lit; do
    path=${lit:1:${#lit}-2}
    grep -qE '(^|/)\.\.(/|$)' <<<"$path" || continue
    inside_repo "$base" "$path" ||
      report "$file" "$line" "\"$path\" from $base/ leaves the repository"
  done < <(grep -oE '"([^"\\]|\\.)*"' <<<"$text" || true)
done < <(git grep --untracked -nE '"([^"\\]|\\.)*\.\.([^"\\]|\\.)*"' -- '*.rs' || true)

# 3. Relative paths in scripts, CI files and manifests, from the file's folder.
while IFS= read -r hit; do
  file=${hit%%:*}
  rest=${hit#*:}
  line=${rest%%:*}
  text=${rest#*:}
  while IFS= read -r path; do
    inside_repo "$(dirname "$file")" "$path" ||
      report "$file" "$line" "\"$path\" from $(dirname "$file")/ leaves the repository"
  done < <(grep -oE '(^|[^.[:alnum:]_-])(\.\./)*\.\.(/[[:alnum:]_.-]+)*' <<<"$text" | sed -E 's/^[^.]//' || true)
done < <(git grep --untracked -nE '(^|[^.])\.\.(/|$|[^.])' -- '*.sh' '.ci/*' '*Cargo.toml' || true)

# 4. Symbolic links.
while IFS= read -r link; do
  target=$(readlink "$link")
  if [ "${target:0:1}" = / ] || ! inside_repo "$(dirname "$link")" "$target"; then
    report "$link" 1 "symbolic link to $target, outside the repository"
  fi
done < <(git ls-files -s | awk '$1 == "120000" { sub(/^[^\t]*\t/, ""); print }')

if [ "$found" -ne 0 ]; then
  echo "error: the lines above read files outside the repository; put the data in tests/data/ (see tests/data/README.md)" >&2
  exit 1
fi
echo "check_paths: no path leaves the repository"
