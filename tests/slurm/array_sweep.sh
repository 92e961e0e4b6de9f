#!/usr/bin/env bash
# Runs a small tdadp sweep as a Slurm job array on a one-node cluster started on localhost,
# merges the shards and checks the result equals the same sweep run locally.
#
# usage: array_sweep.sh TDADP_BINARY WORK_DIR
# exit 0: equal; 77: skipped (Slurm cannot be installed or started here); other: failure.
set -euo pipefail
TDADP=$1
WORK=$2
mkdir -p "$WORK"
cd "$WORK"

need() { command -v "$1" >/dev/null 2>&1; }
have_slurm() { need slurmctld && need slurmd && need sbatch && need sinfo && need munged; }
if ! have_slurm && [ "$(id -u)" = 0 ] && need apt-get; then
  echo "installing slurmctld slurmd slurm-client munge from the Debian packages" >&2
  apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge >apt.log 2>&1 \
    || { apt-get update >>apt.log 2>&1 && apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge >>apt.log 2>&1; } \
    || true
fi
if ! have_slurm; then
  echo "SKIP: Slurm (slurmctld, slurmd, slurm-client, munge) is not installed and cannot be installed here" >&2
  exit 77
fi

PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

# munge: its own key and socket directory, run as the munge user when there is one.
mkdir -p "$WORK/munge" /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
fi
if id munge >/dev/null 2>&1; then
  chown munge:munge /etc/munge/munge.key /run/munge "$WORK/munge"
  chmod 400 /etc/munge/munge.key
  runuser -u munge -- munged --foreground --socket="$WORK/munge/munge.socket" \
    --pid-file="$WORK/munge/munged.pid" --log-file="$WORK/munge/munged.log" --seed-file="$WORK/munge/munged.seed" \
    >"$WORK/munge/munged.out" 2>&1 &
else
  munged --foreground --force --socket="$WORK/munge/munge.socket" --pid-file="$WORK/munge/munged.pid" \
    --log-file="$WORK/munge/munged.log" --seed-file="$WORK/munge/munged.seed" >"$WORK/munge/munged.out" 2>&1 &
fi
PIDS+=($!)
for _ in $(seq 50); do [ -S "$WORK/munge/munge.socket" ] && break; sleep 0.1; done

HOST=$(hostname -s)
CPUS=$(nproc)
mkdir -p "$WORK/state" "$WORK/spool"
cat >"$WORK/slurm.conf" <<CONF
ClusterName=tdadptest
SlurmctldHost=$HOST
SlurmctldParameters=enable_configless
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$WORK/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$WORK/slurm.conf"
slurmctld -D -f "$SLURM_CONF" >"$WORK/slurmctld.out" 2>&1 &
PIDS+=($!)
sleep 1
slurmd -D -f "$SLURM_CONF" >"$WORK/slurmd.out" 2>&1 &
PIDS+=($!)
ok=""
for _ in $(seq 120); do
  if sinfo -h -o "%T" 2>/dev/null | grep -qE "^idle"; then ok=1; break; fi
  sleep 0.5
done
if [ -z "$ok" ]; then
  echo "FAIL: the one-node Slurm cluster did not come up" >&2
  tail -n 20 "$WORK"/slurmctld.log "$WORK"/slurmd.log "$WORK"/slurmctld.out "$WORK"/slurmd.out >&2 || true
  exit 1
fi

cat >"$WORK/sweep.toml" <<'SWEEP'
base = "paper"
samples = 2
sweep_seed = 3
[parameters]
steps = [1000]
plant.soil.k_rc = { uniform = [0.06, 0.2] }
seed = { range = [0, 6] }
[controllers]
adp = "paper"
pid = "paper-pid"
SWEEP

"$TDADP" sweep "$WORK/sweep.toml" --out "$WORK/local" --jobs 2 >"$WORK/local.out" 2>&1
"$TDADP" sweep "$WORK/sweep.toml" --out "$WORK/array" --slurm --runs-per-task 5 >"$WORK/slurm.out"
timeout 300 sbatch --wait "$WORK/array/sweep.sbatch" >"$WORK/sbatch.out" 2>&1 || {
  echo "FAIL: sbatch --wait failed" >&2
  cat "$WORK/sbatch.out" "$WORK"/array/slurm-*.out >&2 2>/dev/null || true
  tail -n 20 "$WORK/slurmctld.log" >&2 || true
  exit 1
}
tasks=$(ls "$WORK"/array/shard-*-of-*.csv | wc -l)
"$TDADP" merge "$WORK/array" >"$WORK/merge.out"
if cmp -s "$WORK/local/results.csv" "$WORK/array/results.csv"; then
  echo "OK: $tasks Slurm array tasks merged into results equal to the local sweep"
else
  echo "FAIL: the merged array results differ from the local sweep" >&2
  diff "$WORK/local/results.csv" "$WORK/array/results.csv" | head >&2
  exit 1
fi
