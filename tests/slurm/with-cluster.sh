#!/usr/bin/env bash
# A private single-node Slurm for the tests (issue 21): starts munge, slurmctld and slurmd with their
# configuration, state, spool and logs in WORK, runs COMMAND with SLURM_CONF pointing there, then
# stops the daemons, and exits with COMMAND's status.
#
#   unshare -n tests/slurm/with-cluster.sh WORK COMMAND [ARGS…]
#
# Run it inside a network namespace of its own that holds only loopback (`unshare -n`): the daemons
# listen on fixed ports there, and nothing they send can leave the machine. It adds a second address
# to `lo` (10.254.0.1/32) because Slurm resolves its listening address with AI_ADDRCONFIG, which
# finds nothing when loopback's 127.0.0.1 is the only address. slurmd drops supplementary groups
# before it starts a job (setgroups(2)), which a user namespace made by `unshare -r` forbids: run as
# real root (scripts/test does). Needs Debian's slurm-wlm and munge (installed by scripts/test).
set -euo pipefail

if [ "$#" -lt 2 ]; then
  echo "usage: unshare -n $0 WORK COMMAND [ARGS…]" >&2
  exit 2
fi
work="$(mkdir -p "$1" && cd "$1" && pwd)"
shift

fail() {
  echo "$0: $*" >&2
  exit 3
}
[ "$(id -u)" -eq 0 ] || fail "slurmd runs jobs as their user and must start as root"
[ "$(cat /proc/self/setgroups 2>/dev/null || echo allow)" = allow ] ||
  fail "setgroups(2) is denied in this user namespace (unshare -r); slurmd needs it: run as real root in \`unshare -n\`"
for tool in munged slurmctld slurmd sbatch sinfo ip; do
  command -v "$tool" >/dev/null || fail "$tool is missing (Debian: slurm-wlm, munge, iproute2; scripts/test installs them)"
done
# Loopback only: refuse to start daemons in a namespace with any other interface.
others="$(ip -o link show | awk -F': ' '{print $2}' | grep -vx lo || true)"
[ -z "$others" ] || fail "not in a loopback-only network namespace (interfaces: $others); run under \`unshare -n\`"
ip link set lo up
ip addr add 10.254.0.1/32 dev lo 2>/dev/null || true

mkdir -p "$work/munge" "$work/state" "$work/spool" "$work/log"
chmod 700 "$work/munge"
head -c 1024 /dev/urandom > "$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<EOF
ClusterName=amc-test
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

pids=()
stop() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap stop EXIT

munged --foreground --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/log/munged.log" --seed-file="$work/munge/seed" 2>"$work/log/munged.err" &
pids+=($!)
for _ in $(seq 1 50); do [ -S "$work/munge/munge.socket" ] && break; sleep 0.1; done
slurmctld -D -i 2>"$work/log/slurmctld.err" &
pids+=($!)
slurmd -D -N localhost 2>"$work/log/slurmd.err" &
pids+=($!)
up=""
for _ in $(seq 1 120); do
  if sinfo -h -o %T 2>/dev/null | grep -qx idle; then up=1; break; fi
  sleep 0.5
done
if [ -z "$up" ]; then
  tail -n 20 "$work"/log/*.log >&2 || true
  fail "the node did not come up within 60 s"
fi

status=0
"$@" || status=$?
exit "$status"
