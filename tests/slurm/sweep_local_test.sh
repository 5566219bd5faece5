#!/bin/bash
# scripts/sweep-local runs a 4-run sweep with GNU parallel (2 at a time), writes its job log,
# and a second run of the same sweep trains nothing again; a sweep killed mid-way (the whole
# process group, SIGKILL) and submitted again finishes only what was missing, with the rows of an
# uninterrupted sweep.
# Usage: sweep_local_test.sh MIRA_BINARY SOURCE_DIR
set -euo pipefail
mira="$1"
src="$2"
command -v parallel >/dev/null || { echo "FAIL: GNU parallel is missing (scripts/test installs it)"; exit 1; }
t="$(mktemp -d /tmp/mira-sweep-local.XXXXXX)"
trap 'rm -rf "$t"' EXIT
cd "$t"
cat > base.yaml <<YAML
extends: $src/configs/doorkey5_ppo.yaml
threads: 1
train:
  total_frames: 4096
YAML
cat > tiny.yaml <<YAML
base: base.yaml
seeds: [0, 1]
grid:
  ppo.epochs: [1, 2]
YAML
MIRA="$mira" "$src/scripts/sweep-local" tiny.yaml -j 2
[ "$(wc -l < sweep-logs/tiny/jobs.txt)" = 4 ] || { echo "FAIL: expected 4 jobs"; exit 1; }
# The job log: a header and one line per job, every exit value 0.
[ "$(tail -n +2 sweep-logs/tiny/joblog | awk '$7 == 0' | wc -l)" = 4 ] || {
  echo "FAIL: job log"; cat sweep-logs/tiny/joblog; exit 1; }
for e in 1 2; do
  for s in 0 1; do
    grep -q '"status": "done"' "runs/tiny/epochs-$e/seed$s/summary.json" || {
      echo "FAIL: runs/tiny/epochs-$e/seed$s"; exit 1; }
  done
done
before="$(cat runs/tiny/*/seed*/progress.csv | md5sum)"
MIRA="$mira" "$src/scripts/sweep-local" tiny.yaml -j 2 2> second.err
grep -c 'already finished' second.err | grep -qx 4 || { echo "FAIL: second run"; cat second.err; exit 1; }
[ "$(cat runs/tiny/*/seed*/progress.csv | md5sum)" = "$before" ] || { echo "FAIL: runs changed"; exit 1; }

# Killed mid-way: one job at a time, killed once the first run is done and the second has logged
# a few iterations past its first checkpoint.
cat > long.yaml <<YAML
base: base.yaml
seeds: [0, 1]
set: {train.total_frames: 65536, train.checkpoint_every: 2}
grid:
  ppo.epochs: [1, 2]
YAML
MIRA="$mira" "$src/scripts/sweep-local" long.yaml -j 1 --runs-root whole 2>/dev/null
setsid env MIRA="$mira" "$src/scripts/sweep-local" long.yaml -j 1 --runs-root cut \
  >/dev/null 2>&1 &
leader=$!
second=""
for _ in $(seq 1 600); do
  second=""
  done_runs="$( (find cut -name summary.json 2>/dev/null || true) | wc -l)"
  for p in cut/long/*/seed*/progress.csv; do
    [ -f "$p" ] && [ ! -f "$(dirname "$p")/summary.json" ] && [ "$(wc -l < "$p")" -ge 4 ] &&
      second="$(dirname "$p")"
  done
  [ "$done_runs" -ge 1 ] && [ -n "$second" ] && break
  sleep 0.05
done
# GNU parallel gives each job its own process group, so kill the whole session setsid made.
for stat in /proc/[0-9]*/stat; do
  pid="${stat#/proc/}"; pid="${pid%/stat}"
  read -r -a f < "$stat" 2>/dev/null || continue
  # Fields after "(comm)": state ppid pgrp session...; comm has no spaces for these programs.
  [ "${f[5]:-}" = "$leader" ] && kill -9 "$pid" 2>/dev/null || true
done
wait "$leader" 2>/dev/null || true
finished="$(find cut -name summary.json | wc -l)"
[ "$finished" -ge 1 ] && [ "$finished" -lt 4 ] && [ -n "$second" ] && [ ! -f "$second/summary.json" ] || {
  echo "FAIL: the kill did not land mid-way ($finished finished, second '$second')"; exit 1; }
MIRA="$mira" "$src/scripts/sweep-local" long.yaml -j 1 --runs-root cut 2> resubmit.err
[ "$(grep -c 'already finished' resubmit.err)" = "$finished" ] || {
  echo "FAIL: resubmit retrained a finished run"; cat resubmit.err; exit 1; }
grep -q "resumed from $second/checkpoints/last.ckpt" resubmit.err || {
  echo "FAIL: resubmit did not resume $second"; cat resubmit.err; exit 1; }
# Every run's rows, less the wall-clock columns, match the uninterrupted sweep's.
strip() { awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) skip[i] = ($i ~ /^time\/(time_elapsed|fps)$/) }
                   { out = ""; for (i = 1; i <= NF; i++) if (!skip[i]) out = out $i ","; print out }' "$1"; }
for run in whole/long/*/seed*; do
  other="cut/${run#whole/}"
  [ "$(strip "$run/progress.csv")" = "$(strip "$other/progress.csv")" ] || {
    echo "FAIL: $other differs from $run"; exit 1; }
  cmp -s "$run/episodes.csv" "$other/episodes.csv" || { echo "FAIL: $other episodes"; exit 1; }
done
echo "PASS: sweep-local ran 4 jobs with GNU parallel, a second pass trained nothing, and a" \
     "sweep killed mid-way finished only what was missing"
