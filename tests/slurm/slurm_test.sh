#!/bin/bash
# A single-node Slurm cluster on localhost in a temporary folder runs a 4-task array sweep of
# tiny training runs from `mira sweep --emit slurm`; the test checks the four run folders and a
# report over them, then stops only the daemons it started, by their process ids.
# Needs root and Debian's slurmctld slurmd slurm-client munge (scripts/test installs them).
# Usage: slurm_test.sh MIRA_BINARY SOURCE_DIR
set -euo pipefail
mira="$1"
src="$2"
for tool in slurmctld slurmd sbatch munged; do
  if ! command -v "$tool" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$tool" ]; then
    echo "FAIL: $tool is not installed (scripts/test installs slurmctld slurmd slurm-client munge)"
    exit 1
  fi
done
if [ "$(id -u)" != 0 ]; then
  echo "FAIL: a local Slurm cluster needs root (its daemons run as root here)"
  exit 1
fi
export PATH="$PATH:/usr/sbin"
t="$(mktemp -d /tmp/mira-slurm.XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$t"
}
trap cleanup EXIT
chmod 700 "$t"
mkdir -p "$t/state" "$t/spool" "$t/logs" "$t/munge"
chmod 700 "$t/munge"

# munge with a key and socket of its own.
dd if=/dev/urandom of="$t/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$t/munge/munge.key"
munged --foreground --force --key-file="$t/munge/munge.key" --socket="$t/munge/munge.sock" \
  --pid-file="$t/munge/munged.pid" --log-file="$t/munge/munged.log" \
  --seed-file="$t/munge/munged.seed" > "$t/munge/stdout.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [ -S "$t/munge/munge.sock" ] && break; sleep 0.1; done
[ -S "$t/munge/munge.sock" ] || { echo "FAIL: munged did not start"; cat "$t/munge/munged.log"; exit 1; }

# Two free ports for the controller and the node daemon.
port() {
  local p
  while true; do
    p=$((20000 + RANDOM % 40000))
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return; }  # nothing listens
  done
}
ctl_port="$(port)"
node_port="$(port)"
cpus="$(nproc)"
cat > "$t/slurm.conf" <<CONF
ClusterName=miratest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$t/munge/munge.sock
SlurmctldPort=$ctl_port
SlurmdPort=$node_port
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/slurmctld.log
SlurmdLogFile=$t/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
NodeName=localhost CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$t/slurm.conf"
slurmctld -D -f "$t/slurm.conf" > "$t/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$t/slurm.conf" -N localhost > "$t/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 150); do
  if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
  sleep 0.2
done
if ! sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
  echo "FAIL: the Slurm node did not come up"
  sinfo || true
  tail -20 "$t/slurmctld.log" "$t/slurmd.log" || true
  exit 1
fi

# The sweep: 2 variants x 2 seeds of a tiny DoorKey-5x5 PPO run.
mkdir -p "$t/work"
cat > "$t/work/base.yaml" <<YAML
extends: $src/configs/doorkey5_ppo.yaml
threads: 1
train:
  total_frames: 4096
YAML
cat > "$t/work/sweep.yaml" <<YAML
sweep: slurm_tiny
base: base.yaml
seeds: 2
variants:
  - {name: ppo}
  - {name: random, set: {method: random}}
YAML
cd "$t/work"
"$mira" sweep sweep.yaml --emit slurm --mira "$mira" --cpus-per-task 1 --log-dir "$t/logs" -o job.sh
grep -q -- '--array=0-3' job.sh || { echo "FAIL: not a 4-task array"; cat job.sh; exit 1; }
timeout 300 sbatch --wait --quiet job.sh || {
  echo "FAIL: the array job failed"
  cat "$t"/logs/* 2>/dev/null || true
  tail -20 "$t/slurmctld.log" "$t/slurmd.log" || true
  exit 1
}
for v in ppo random; do
  for s in 0 1; do
    f="runs/slurm_tiny/$v/seed$s/summary.json"
    [ -f "$f" ] || { echo "FAIL: $f is missing"; cat "$t"/logs/* || true; exit 1; }
    grep -q '"status": "done"' "$f" || { echo "FAIL: $f is not done"; exit 1; }
  done
done
report="$("$mira" report runs/slurm_tiny --by variant --metric final_return --format csv)"
echo "$report"
[ "$(echo "$report" | grep -c ',final_return,2,2,')" = 2 ] || { echo "FAIL: report"; exit 1; }
# Submitting again finds every run finished: nothing is trained twice.
before="$(cat runs/slurm_tiny/*/seed*/progress.csv | md5sum)"
timeout 300 sbatch --wait --quiet job.sh
finished="$(cat "$t"/logs/*.out | grep -c 'already finished' || true)"
[ "$finished" = 4 ] || { echo "FAIL: resubmitted, $finished of 4 tasks found their run finished"; exit 1; }
[ "$(cat runs/slurm_tiny/*/seed*/progress.csv | md5sum)" = "$before" ] || {
  echo "FAIL: resubmitting changed a finished run"; exit 1; }
echo "PASS: 4 Slurm array tasks ran the sweep and the report read them"
