#!/usr/bin/env bash
# Fresh-clone `.ci/run` of one commit, N times, alternating a quiet machine and one core kept busy
# (`python3 -c "while True: pass"`); one markdown row per run on stdout (docs/suite_runs.md).
# usage: scripts/ci_repeat.sh [COMMIT] [N]      (default: HEAD, 10)
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
commit=$(git -C "$ROOT" rev-parse --short "${1:-HEAD}")
n=${2:-10}
work=${CI_REPEAT_DIR:-/tmp/ci_repeat}
mkdir -p "$work"
echo "| run | commit | load | result | pytest | whole .ci/run |"
echo "|---|---|---|---|---|---|"
for i in $(seq 1 "$n"); do
  if [ $((i % 2)) = 1 ]; then load=quiet; else load="one core busy"; fi
  d=$(mktemp -d "$work/run$i.XXXX")
  [ -d "$ROOT/../shared" ] && cp -r "$ROOT/../shared" "$d/"
  git clone -q "$ROOT" "$d/p" && git -C "$d/p" checkout -q "$commit"
  hog=
  if [ "$load" != quiet ]; then python3 -c "while True: pass" & hog=$!; fi
  s=$(date +%s)
  (cd "$d/p" && CI=true bash .ci/run) > "$d/out" 2>&1; rc=$?
  e=$(date +%s)
  [ -n "$hog" ] && kill "$hog"
  summary=$(grep -E '^=+ .*(passed|failed).* in [0-9.]+s' "$d/out" | tail -1 | sed -E 's/^=+ //; s/ =+$//')
  result=${summary% in *}; pytest_s=$(echo "$summary" | sed -E 's/.* in ([0-9.]+)s.*/\1/')
  echo "| $i | $commit | $load | $([ $rc = 0 ] && echo pass || echo "**fail**"): $result | ${pytest_s} s | $((e - s)) s |"
  [ $rc = 0 ] && rm -rf "$d/p"
done
