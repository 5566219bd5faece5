#!/bin/bash
# scripts/sweep-local runs a 4-run sweep with GNU parallel (2 at a time), writes its job log,
# and a second run of the same sweep trains nothing again.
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
echo "PASS: sweep-local ran 4 jobs with GNU parallel and a second pass trained nothing"
