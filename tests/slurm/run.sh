#!/usr/bin/env bash
# A real Slurm test on this machine: installs Debian's Slurm and munge if
# missing, starts slurmctld and slurmd on 127.0.0.1 with a configuration
# written here, runs a reduced fig3d sweep as a 4-task job array, merges
# the shards and compares them with an unsharded run. It stops only the
# daemons it started and contacts no address outside this machine.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin="${CARGO_TARGET_DIR:-$root/target}/debug/idmp"
[ -x "$bin" ] || (cd "$root" && cargo build --quiet)
started=$(date +%s)

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v slurmd >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "[slurm-test] installing slurm-wlm and munge"
  apt-get update -qq >/dev/null
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

work=$(mktemp -d /tmp/idmp-slurm.XXXXXX)
pids=()
munge_started=""
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  if [ -n "$munge_started" ] && [ -f /run/munge/munged.pid ]; then
    kill "$(cat /run/munge/munged.pid)" 2>/dev/null || true
  fi
}
trap cleanup EXIT

# munge: no systemd here, so start it by hand unless it already answers.
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  chmod 400 /etc/munge/munge.key
  mkdir -p /run/munge && chown munge:munge /run/munge
  su -s /bin/sh munge -c /usr/sbin/munged
  munge_started=yes
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi

host=$(hostname -s)
mkdir -p "$work/state" "$work/spool"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=idmp
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=idmp Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -D -i >"$work/slurmctld.out" 2>&1 & pids+=($!)
slurmd -D >"$work/slurmd.out" 2>&1 & pids+=($!)
for _ in $(seq 300); do
  state=$(sinfo -h -o %T 2>/dev/null | head -1 || true)
  [ "$state" = "idle" ] && break
  sleep 0.1
done
[ "$state" = "idle" ] || { echo "[slurm-test] node never became idle ($state)"; tail -20 "$work/slurmctld.log" "$work/slurmd.log"; exit 1; }

# fig3d reduced to 20 experiments per learning rate (100 sessions).
manifest="$work/fig3d-small.json"
sed 's/"replicates": 100/"replicates": 20/' "$root/experiments/fig3d.json" > "$manifest"
grep -q '"replicates": 20' "$manifest"

sbatch --parsable --array=0-3 --output="$work/shard-%a.log" \
  --wrap "$bin run $manifest --shard slurm --out $work/shard-\$SLURM_ARRAY_TASK_ID --chunk-size 8 && touch $work/done-\$SLURM_ARRAY_TASK_ID" \
  > "$work/job"
echo "[slurm-test] submitted job array $(cat "$work/job") (4 tasks)"
for _ in $(seq 1200); do
  [ "$(ls "$work"/done-* 2>/dev/null | wc -l)" -eq 4 ] && break
  sleep 0.1
done
if [ "$(ls "$work"/done-* 2>/dev/null | wc -l)" -ne 4 ]; then
  echo "[slurm-test] the job array did not finish in 120 s"; cat "$work"/shard-*.log || true; exit 1
fi

"$bin" merge --out "$work/merged" "$work"/shard-0 "$work"/shard-1 "$work"/shard-2 "$work"/shard-3 >/dev/null
"$bin" run "$manifest" --out "$work/full" >/dev/null 2>&1
"$bin" compare "$work/merged" "$work/full"
echo "[slurm-test] ok: 4 Slurm array shards merged equal an unsharded run ($(( $(date +%s) - started )) s)"
rm -rf "$work"
