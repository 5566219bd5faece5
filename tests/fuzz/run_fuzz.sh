#!/usr/bin/env bash
# Runs a libFuzzer target on its inputs: every corpus and regression input once, then, for
# SECONDS > 0, fuzzing from a copy of the corpus in a temporary folder (the source tree is never
# written). Fails on any crash, leak, timeout or sanitizer report, and when the corpus is empty.
# Usage: run_fuzz.sh TARGET_BINARY CORPUS_DIR REGRESSIONS_DIR SECONDS [DICTIONARY]
set -euo pipefail
target=$1 corpus=$2 regressions=$3 seconds=$4 dict=${5:-}
if [[ ! -d "$corpus" ]] || [[ -z "$(ls -A "$corpus")" ]]; then
  echo "run_fuzz: no corpus in $corpus" >&2
  exit 1
fi
limits=(-rss_limit_mb=1024 -timeout=5 -max_len=65536)
[[ -n "$dict" ]] && limits+=(-dict="$dict")
inputs=("$corpus")
[[ -d "$regressions" ]] && inputs+=("$regressions")
work=$(mktemp -d "${TMPDIR:-/tmp}/mira-fuzz-run.XXXXXX")
trap 'rm -rf "$work"' EXIT
if ((seconds == 0)); then
  # -runs=0: each input runs once, nothing is fuzzed or written.
  "$target" -runs=0 "${limits[@]}" -artifact_prefix="$work/" "${inputs[@]}"
  exit
fi
# New inputs go to the first folder: the copy.
cp -R "$corpus" "$work/corpus"
inputs[0]=$work/corpus
"$target" -max_total_time="$seconds" "${limits[@]}" -artifact_prefix="$work/" \
  -print_final_stats=1 "${inputs[@]}"
