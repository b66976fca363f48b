#!/usr/bin/env bash
# End-to-end test of `gearc cluster slurm` on a real Slurm (docs/cluster.md).
#
# Installs Slurm and munge from Debian's packages when they are missing, starts munged,
# slurmctld and slurmd for this one machine on loopback (configuration, key, state and
# logs in a temporary folder; ports of its own), then:
#   1. runs a 12-run sweep of models/uofa_stage2.gear on this machine (the reference);
#   2. writes the same sweep's job scripts with `gearc cluster slurm` (4 array tasks)
#      and submits the array and its merge (--dependency=afterany);
#   3. cancels task 2 while it runs: the merge still runs, finds shard 2 incomplete
#      (`gearc sweep --status`) and fails, naming it;
#   4. re-submits task 2 alone (sbatch --array=2) and the merge again;
#   5. checks that the merged table equals the reference (every value, row order aside;
#      wall times excepted).
# It stops every daemon it started (also on failure or Ctrl-C) and removes the
# temporary folder (KEEP=1 keeps it). Without root or apt-get, when Slurm is missing,
# it says why and skips (exit 0). Exit 1 when a check fails.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
started_at=$(date +%s)

say() { echo "slurm-e2e: $*"; }
skip() {
  say "skipped: $*"
  exit 0
}

tools=(slurmctld slurmd sbatch squeue scontrol scancel sinfo munged)
have_slurm() {
  local t
  for t in "${tools[@]}"; do
    command -v "$t" >/dev/null 2>&1 || return 1
  done
}
export PATH="$PATH:/usr/sbin:/sbin"
if ! have_slurm; then
  [ "$(id -u)" = 0 ] || skip "Slurm is not installed, and installing it needs root"
  command -v apt-get >/dev/null 2>&1 || skip "Slurm is not installed, and there is no apt-get"
  say "installing slurm-wlm and munge from Debian's packages"
  if ! { DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      slurm-wlm munge; } >/dev/null 2>&1; then
    skip "apt-get could not install slurm-wlm and munge"
  fi
  have_slurm || skip "slurm-wlm is installed but its commands are not on PATH"
fi
[ "$(id -u)" = 0 ] || skip "slurmd runs jobs as their users, which needs root"

# GEARC: the binary to test (scripts/test.sh passes the one `cargo test` built).
gearc=${GEARC:-}
if [ -z "$gearc" ]; then
  cargo build --quiet
  gearc=$root/target/debug/gearc
fi
[ -x "$gearc" ] || { say "FAILED: $gearc is not an executable"; exit 1; }
gearc=$(cd "$(dirname "$gearc")" && pwd)/$(basename "$gearc")

work=$(mktemp -d -t gearc-slurm-e2e.XXXXXX)
chmod 755 "$work"
pids=()
jobs_submitted=()
cleanup() {
  local status=$?
  trap - EXIT INT TERM
  if [ ${#jobs_submitted[@]} -gt 0 ]; then
    scancel "${jobs_submitted[@]}" >/dev/null 2>&1 || true
    for _ in $(seq 1 50); do
      [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  local p
  for p in "${pids[@]}"; do
    kill "$p" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    for _ in $(seq 1 50); do
      kill -0 "$p" 2>/dev/null || break
      sleep 0.2
    done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$status" != 0 ] && [ -d "$work" ]; then
    for log in "$work"/log/*.log "$work"/cluster/logs/*.out; do
      [ -f "$log" ] || continue
      echo "---- $log (last lines)"
      tail -n 15 "$log"
    done
  fi
  if [ "${KEEP:-0}" = 1 ]; then
    say "kept $work"
  else
    rm -rf "$work"
  fi
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

fail() {
  say "FAILED: $*"
  exit 1
}

# Waits (up to $2 seconds) until the command $1 succeeds.
wait_for() {
  local what=$1 limit=$2 t=0
  until eval "$what"; do
    t=$((t + 1))
    [ "$t" -le $((limit * 5)) ] || return 1
    sleep 0.2
  done
}

# A TCP port nobody listens on, from 20000 up.
free_port() {
  local p
  for p in $(seq "$1" $(($1 + 500))); do
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
      echo "$p"
      return
    fi
  done
  fail "no free port from $1"
}

mkdir -p "$work"/{munge,state,spool,log,run}
chmod 755 "$work/munge"

# munge: its own key and socket, so nothing of the machine's is touched.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
socket=$work/munge/munge.socket
munged --force --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/run/munged.pid" --log-file="$work/log/munged.log" \
  --seed-file="$work/munge/munged.seed" 2>"$work/log/munged.err" ||
  fail "munged did not start: $(cat "$work/log/munged.err")"
wait_for '[ -s "$work/run/munged.pid" ]' 10 || fail "munged wrote no pid file"
pids+=("$(cat "$work/run/munged.pid")")

ctld_port=$(free_port 20817)
slurmd_port=$(free_port $((ctld_port + 1)))
cpus=$(nproc)
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=gearc-e2e
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SlurmdParameters=config_overrides
MpiDefault=none
ReturnToService=2
MinJobAge=600
KillWait=5
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=e2e NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=e2e Nodes=e2e Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -i -f "$SLURM_CONF" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N e2e -f "$SLURM_CONF" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
wait_for '[ "$(sinfo -h -n e2e -o %t 2>/dev/null)" = idle ]' 60 ||
  fail "the node did not come up idle: $(sinfo -h -N -o '%N %t %E' 2>&1)"
say "slurmctld (port $ctld_port), slurmd (port $slurmd_port) and munged are up; $cpus CPUs"

grid=(models/uofa_stage2.gear --param crack=0:0.1:0.5 --cases 1,8 --t-end 0.05s)

t0=$(date +%s)
"$gearc" sweep "${grid[@]}" -q -o "$work/whole" >/dev/null ||
  fail "the single-machine sweep failed"
say "single-machine sweep: 12 runs in $(($(date +%s) - t0)) s"

out=$work/cluster
"$gearc" cluster slurm "${grid[@]}" --tasks 4 --cpus-per-task 1 --time 00:10:00 \
  --merge-time 00:05:00 -o "$out" >"$work/log/cluster.out" ||
  fail "gearc cluster slurm failed: $(cat "$work/log/cluster.out")"

# Job states stay known for MinJobAge (600 s) after the jobs end.
state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2; }
ended() {
  case "$(state "$1")" in
    COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | PREEMPTED) return 0 ;;
    *) return 1 ;;
  esac
}

t1=$(date +%s)
jid=$(sbatch --parsable "$out/slurm/sweep.sbatch")
jid=${jid%%;*}
jobs_submitted+=("$jid")
mid=$(sbatch --parsable --dependency=afterany:"$jid" "$out/slurm/merge.sbatch")
mid=${mid%%;*}
jobs_submitted+=("$mid")
say "submitted array $jid (4 tasks) and merge $mid"

# Cancel task 2 mid-run: once its first run is in its table (of 3).
table2=$out/shard-2/results.csv
rows_of() { [ -f "$1" ] && echo $(($(wc -l <"$1") - 1)) || echo 0; }
t=0
until [ "$(rows_of "$table2")" -ge 1 ]; do
  t=$((t + 1))
  [ "$t" -le 6000 ] || fail "task ${jid}_2 wrote no row in 300 s"
  sleep 0.05
done
scancel "${jid}_2"
wait_for 'ended "${jid}_2"' 60 || fail "task ${jid}_2 did not end when cancelled"
[ "$(state "${jid}_2")" = CANCELLED ] ||
  fail "task ${jid}_2 ended $(state "${jid}_2") before it could be cancelled"
rows=$(rows_of "$table2")
[ "$rows" -lt 3 ] || fail "task ${jid}_2 finished its 3 runs before it was cancelled"
say "cancelled task ${jid}_2 mid-run, with $rows of its 3 runs in its table"

wait_for 'ended "$mid"' 240 || fail "the first merge job did not end"
merge_log=$out/logs/gearc-uofa_stage2-merge-$mid.out
[ "$(state "$mid")" = FAILED ] ||
  fail "the merge after a cancelled task ended $(state "$mid"), not FAILED"
grep -q "shard 2/4" "$merge_log" || fail "the merge's log does not name shard 2/4"
grep -q "sbatch --array=2" "$merge_log" || fail "the merge's log does not say what to re-submit"
say "the merge job failed as it should, naming shard 2/4"

jid2=$(sbatch --parsable --array=2 "$out/slurm/sweep.sbatch")
jid2=${jid2%%;*}
jobs_submitted+=("$jid2")
mid2=$(sbatch --parsable --dependency=afterany:"$jid2" "$out/slurm/merge.sbatch")
mid2=${mid2%%;*}
jobs_submitted+=("$mid2")
say "re-submitted task 2 as $jid2 and the merge as $mid2"
wait_for 'ended "$mid2"' 240 || fail "the second merge job did not end"
[ "$(state "$mid2")" = COMPLETED ] || fail "the second merge ended $(state "$mid2")"
for k in 1 3 4; do
  [ "$(state "${jid}_$k")" = COMPLETED ] || fail "task ${jid}_$k ended $(state "${jid}_$k")"
done
log2=$out/logs/gearc-uofa_stage2-${jid2}_2.out
grep -q "shard 2/4" "$log2" || fail "the re-submitted task did not run shard 2/4"
grep -q "$((3 - rows)) done now, $rows already in the table" "$log2" ||
  fail "the re-submitted task did not resume its table: $(cat "$log2")"
slurm_wall=$(($(date +%s) - t1))

"$gearc" sweep --status "$out"/shard-{1..4} >"$work/log/status.out" ||
  fail "gearc sweep --status says the sweep is not complete: $(cat "$work/log/status.out")"

# The tables without their wall_time column, rows sorted.
strip() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_time") w = i }
    { line = ""; for (i = 1; i <= NF; i++) if (i != w) line = line (i > 1 ? "," : "") $i; print line }' "$1" |
    { IFS= read -r header; echo "$header"; sort; }
}
strip "$work/whole/results.csv" >"$work/whole.txt"
strip "$out/merged/results.csv" >"$work/merged.txt"
[ "$(wc -l <"$work/merged.txt")" = 13 ] || fail "the merged table has $(($(wc -l <"$work/merged.txt") - 1)) rows, not 12"
if grep -v '^key,' "$work/merged.txt" | grep -q ',failed,'; then
  fail "the merged table has failed runs"
fi
diff "$work/whole.txt" "$work/merged.txt" >"$work/log/diff.out" ||
  fail "the merged table differs from the single-machine sweep: $(head -c 2000 "$work/log/diff.out")"
for f in results.arrow sweep.json trends; do
  [ -e "$out/merged/$f" ] || fail "the merged folder has no $f"
done
say "the merged table equals the single-machine sweep (12 runs, every value)"
say "passed: $slurm_wall s from the first sbatch to the merged table (with the cancel and re-submit), $(($(date +%s) - started_at)) s in all"
