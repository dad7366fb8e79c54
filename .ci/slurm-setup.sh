#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the `cargo xtask ablate --executor slurm` smoke
# test: installs Debian's slurm-wlm and munge, writes a slurm.conf for this host, starts munged,
# slurmctld and slurmd, and waits until `sinfo` shows the node idle.
#
# Never fails CI: where it cannot (no apt-get, not root and no password-less sudo, Debian's mirrors
# unreachable, a daemon that does not come up) it says why and exits 0; the smoke test then finds
# no `sbatch` (or no idle node) and skips itself.
set -uo pipefail

start=$(date +%s)
skip() {
    echo "SKIPPED: slurm-setup: $*" >&2
    exit 0
}
elapsed() { echo "$(($(date +%s) - start)) s"; }

if [ "$(id -u)" -eq 0 ]; then
    SUDO=()
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
    SUDO=(sudo -n)
else
    skip "not root and no password-less sudo"
fi
as_root() { "${SUDO[@]}" "$@"; }

if ! command -v sbatch >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    command -v apt-get >/dev/null || skip "no apt-get (not a Debian-like system)"
    echo "slurm-setup: installing slurm-wlm and munge from Debian's packages" >&2
    as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null ||
        skip "apt-get update failed (are Debian's mirrors reachable?)"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge >/dev/null || skip "apt-get install slurm-wlm munge failed"
    echo "slurm-setup: installed after $(elapsed)" >&2
fi

# Already up (a second call in the same machine's life): nothing to do.
if sinfo -h -o '%T' 2>/dev/null | grep -q -E '^(idle|mixed|allocated)'; then
    echo "slurm-setup: cluster already up ($(elapsed))" >&2
    sinfo
    exit 0
fi

host=$(hostname -s)
cpus=$(nproc)
# Leave some memory to the controller and the OS; Slurm refuses a node that has less than it claims.
mem_mb=$(($(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) * 9 / 10))
conf_dir=/etc/slurm
[ -d /etc/slurm-llnl ] && [ ! -d /etc/slurm ] && conf_dir=/etc/slurm-llnl
as_root mkdir -p "$conf_dir" /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge

# proctrack/linuxproc and task/none: no cgroups, which containers and CI sandboxes often lack.
as_root tee "$conf_dir/slurm.conf" >/dev/null <<EOF
ClusterName=local
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

# munge: a key (the package's postinst usually made one) and the daemon, as the munge user.
if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then
        as_root mungekey --create --keyfile /etc/munge/munge.key || skip "cannot create a munge key"
    else
        as_root dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
fi
as_root chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null
as_root chmod 0400 /etc/munge/munge.key
if ! pgrep -x munged >/dev/null; then
    as_root runuser -u munge -- /usr/sbin/munged || skip "munged did not start"
fi
munge -n | unmunge >/dev/null 2>&1 || skip "munge does not round-trip a credential"

pgrep -x slurmctld >/dev/null || as_root slurmctld || skip "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
pgrep -x slurmd >/dev/null || as_root slurmd || skip "slurmd did not start (see /var/log/slurm/slurmd.log)"

for _ in $(seq 1 30); do
    if sinfo -h -o '%T' 2>/dev/null | grep -q -E '^(idle|mixed|allocated)'; then
        echo "slurm-setup: single-node cluster up after $(elapsed)" >&2
        sinfo
        exit 0
    fi
    sleep 1
done
sinfo >&2 || true
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 2>/dev/null || true
skip "the node did not come up idle within 30 s"
