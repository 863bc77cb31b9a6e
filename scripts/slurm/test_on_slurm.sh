#!/usr/bin/env bash
# The sharded build-views on a real, one-node Slurm cluster on 127.0.0.1 (issue 7):
# installs slurm-wlm and munge from Debian when missing, starts munged, slurmctld and slurmd
# with a private configuration, submits the array build of a small pack (4 tasks) and the
# merge with submit_build_views.sh, checks the pack is byte-identical to a single-process
# build, then cancels one task of a second run mid-way, resubmits, and checks again. Every
# daemon it started is stopped by process id on the way out, success or not.
#   scripts/slurm/test_on_slurm.sh PROTOFIND_BINARY
# Exit 77 (skipped) when not root or not on Debian.
set -euo pipefail
pf=${1:?usage: test_on_slurm.sh PROTOFIND_BINARY}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [[ $(id -u) -ne 0 ]]; then echo "SKIP: needs root to run Slurm's daemons"; exit 77; fi
if ! grep -qi debian /etc/os-release 2>/dev/null; then echo "SKIP: not Debian"; exit 77; fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  if ! apt-get install -y -q slurm-wlm munge >/dev/null 2>&1; then
    if ! { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q slurm-wlm munge >/dev/null 2>&1; }; then
      echo "SKIP: slurm-wlm and munge are not installed and apt-get could not install them (no Debian archive?)"
      exit 77
    fi
  fi
fi

work=$(mktemp -d /tmp/protofind-slurm.XXXXXX)
chmod 755 "$work"
pids=()
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [[ $rc -ne 0 ]]; then
    echo "--- slurmctld log"; tail -20 "$work/slurmctld.log" 2>/dev/null || true
    echo "--- slurmd log"; tail -20 "$work/slurmd.log" 2>/dev/null || true
  fi
  rm -rf "$work"
  exit $rc
}
trap cleanup EXIT

# munge, private socket and key.
mkdir -p "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged -f --key-file="$work/munge/munge.key" --socket="$work/munge/socket" --pid-file="$work/munge/pid" \
  --log-file="$work/munge/log" --seed-file="$work/munge/seed" -F >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 50); do [[ -S $work/munge/socket ]] && break; sleep 0.1; done

# One node, named localhost, with what slurmd -C reads off this machine.
node=$(slurmd -C | head -1 | sed 's/^NodeName=[^ ]*/NodeName=localhost NodeAddr=127.0.0.1/')
port=$(( 20000 + RANDOM % 20000 ))
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<EOF
ClusterName=protofind
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
KillWait=5
$node State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >/dev/null 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 100); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.2; done
sinfo -h -o %T | grep -q idle || { echo "FAIL: the node did not come up"; exit 1; }
echo "slurm up: $(sinfo -h -o '%P %D %T %c')"

# A small pack: two generated models.
export PROTOFIND=$pf
data=$work/data
mkdir -p "$data"
"$pf" --log-level warn make-database --out "$data/db" --instances-per-class 4 --outliers-per-kind 0 >/dev/null
"$pf" --log-level warn fetch-models --query cup --source "$data/db" --out "$data/models" --count 2 --no-cache >/dev/null
cat > "$data/range.yaml" <<EOF
longitude_min_deg: -90
longitude_max_deg: 90
latitude_min_deg: 20
latitude_max_deg: 50
roll_min_deg: -5
roll_max_deg: 5
distance_min_m: 0.5
distance_max_m: 0.7
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
EOF
args=(--models "$data/models" --pose-range "$data/range.yaml" --finest-level 1 --max-views-per-level 100000 --block-views 64)
"$pf" --log-level warn build-views "${args[@]}" --out "$data/single.h5" >/dev/null

cd "$data"  # the tasks' slurm-*.out files go here
wait_gone() {  # job ids...; fails after 150 s
  for _ in $(seq 750); do
    [[ -z $(squeue -h -j "$(IFS=,; echo "$*")" 2>/dev/null) ]] && return 0
    sleep 0.2
  done
  echo "FAIL: jobs $* still queued"; squeue; return 1
}

# Run 1: the array and the merge, as a lab would submit them.
out=$(bash "$here/submit_build_views.sh" -n 4 -c 1 -t 00:10:00 -- "${args[@]}" --out "$data/array.h5")
array=$(echo "$out" | sed -n 's/^array job: //p'); merge=$(echo "$out" | sed -n 's/^merge job: //p')
wait_gone "$array" "$merge"
cmp "$data/single.h5" "$data/array.h5" || { echo "FAIL: the merged pack differs from the single build"; exit 1; }
echo "run 1: 4 tasks + merge: the same bytes as one process"

# Run 2: cancel one task while it runs (Slurm sends SIGTERM), then resubmit the same array.
out=$(bash "$here/submit_build_views.sh" -n 4 -c 1 -t 00:10:00 -- "${args[@]}" --out "$data/again.h5")
array=$(echo "$out" | sed -n 's/^array job: //p'); merge=$(echo "$out" | sed -n 's/^merge job: //p')
# Wait until task 1 has finished some units and its protofind catches SIGTERM, then cancel it.
# (Before protofind has set up its handler, a cancel kills it silently: RUNNING in squeue and
# units in the shared folder, which the other tasks fill too, do not say that it has.)
parts=$data/again.h5.parts
catches_term() {  # pid: whether the process has a SIGTERM handler (bit 14 of SigCgt)
  local mask
  mask=$(awk '/^SigCgt/ {print $2}' "/proc/$1/status" 2>/dev/null) || return 1
  [[ -n $mask ]] && (( (16#$mask >> 14) & 1 ))
}
for _ in $(seq 400); do
  pid=$(pgrep -f -- "build-views --shard 1/4 .*again.h5" | head -1 || true)
  [[ -n $pid ]] && catches_term "$pid" && [[ $(ls "$parts/units" 2>/dev/null | wc -l) -ge 4 ]] && break
  sleep 0.05
done
scancel "${array}_1"
sleep 1
scancel "$merge" 2>/dev/null || true  # its dependency can no longer be met
wait_gone "$array" "$merge"
[[ ! -e $data/again.h5 ]] || { echo "FAIL: a pack appeared although a task was cancelled"; exit 1; }
[[ ! -e $parts/shard-1-of-4.done ]] || { echo "FAIL: task 1 finished before it could be cancelled (make the work larger)"; exit 1; }
kept=$(ls "$parts/units" | wc -l)
grep -q "stopped by a signal" slurm-"${array}"_1.out || { echo "FAIL: task 1 did not stop cleanly:"; cat slurm-"${array}"_1.out; exit 1; }
echo "run 2: task 1 cancelled mid-way ($kept units on disk, no pack)"
out=$(bash "$here/submit_build_views.sh" -n 4 -c 1 -t 00:10:00 -- "${args[@]}" --out "$data/again.h5")
array=$(echo "$out" | sed -n 's/^array job: //p'); merge=$(echo "$out" | sed -n 's/^merge job: //p')
wait_gone "$array" "$merge"
cmp "$data/single.h5" "$data/again.h5" || { echo "FAIL: the resumed pack differs from the single build"; exit 1; }
grep -q "rendered now: 0)" slurm-"${array}"_0.out || { echo "FAIL: the resubmitted task 0 rendered again:"; cat slurm-"${array}"_0.out; exit 1; }
echo "run 2: a task cancelled mid-way, the array resubmitted: the same bytes"
echo "PASS ($SECONDS s)"
