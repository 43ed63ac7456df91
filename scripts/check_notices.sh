#!/usr/bin/env bash
# Every file under assets/, models/ and tests/data/ must be covered by THIRD_PARTY.md:
# matched by a `path-glob | entry` line of its ```notices block, whose entry is the id
# (in backticks) at the end of one of its headings. Also fails on globs that match
# nothing (stale lines). `*` in a glob matches `/` too (bash [[ == ]] patterns).
set -euo pipefail
cd "$(dirname "$0")/.."
notices=THIRD_PARTY.md
dirs=(assets models tests/data)

# The files that would ship: tracked plus untracked-but-not-ignored; `find` outside git.
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files --cached --others --exclude-standard -- "${dirs[@]}" | sort -u)
else
  mapfile -t files < <(find "${dirs[@]}" -type f | sort)
fi
# A file staged as deleted or moved away is still listed by --cached: keep what exists.
existing=()
for f in "${files[@]}"; do [[ -f $f ]] && existing+=("$f"); done
files=("${existing[@]}")

globs=() entries=()
in_block=0
while IFS= read -r line; do
  if (( in_block == 0 )); then
    [[ $line == '```notices'* ]] && in_block=1
    continue
  fi
  [[ $line == '```'* ]] && break
  [[ -z ${line//[[:space:]]/} || $line == \#* ]] && continue
  glob=$(sed -E 's/^[[:space:]]*([^|]*[^|[:space:]])[[:space:]]*\|.*$/\1/' <<<"$line")
  entry=$(sed -E 's/^[^|]*\|[[:space:]]*([^[:space:]]+)[[:space:]]*$/\1/' <<<"$line")
  if [[ $glob == "$line" || $entry == "$line" ]]; then
    echo "check_notices: malformed line in $notices: $line" >&2
    exit 2
  fi
  globs+=("$glob") entries+=("$entry")
done <"$notices"
if (( ${#globs[@]} == 0 )); then
  echo "check_notices: no \`\`\`notices block in $notices" >&2
  exit 2
fi

status=0
for i in "${!entries[@]}"; do
  if ! grep -qE "^#+ .*\`${entries[$i]}\`[[:space:]]*$" "$notices"; then
    echo "check_notices: entry '${entries[$i]}' (for ${globs[$i]}) has no heading ending in \`${entries[$i]}\`" >&2
    status=1
  fi
done

used=()
for f in "${files[@]}"; do
  hit=
  for i in "${!globs[@]}"; do
    # shellcheck disable=SC2053  # the right side is a pattern on purpose
    if [[ $f == ${globs[$i]} ]]; then hit=1; used[i]=1; fi
  done
  if [[ -z $hit ]]; then
    echo "check_notices: not covered by $notices: $f" >&2
    status=1
  fi
done
for i in "${!globs[@]}"; do
  if [[ -z ${used[i]:-} ]]; then
    echo "check_notices: stale line in $notices, matches no file: ${globs[$i]}" >&2
    status=1
  fi
done

if (( status == 0 )); then
  echo "check_notices: ${#files[@]} files under ${dirs[*]} covered by $notices"
fi
exit "$status"
