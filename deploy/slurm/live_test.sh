#!/usr/bin/env bash
# Live test of the Slurm deployment on a real one-node cluster on localhost (see docs/cluster.md):
# installs slurm-wlm and munge from the package registry when they are missing, starts munged,
# slurmctld and slurmd with a private configuration, and then
#   1. runs a small evaluation as a 4-task job array with one shard failing on purpose, checks
#      that the failure names the shard and its log, resubmits only that shard, merges, and
#      compares the merged episodes.csv, summary.json and failures.csv with a single-machine run,
#      byte for byte;
#   2. times a 1-task and a 2-task array of the same evaluation (the speed-up on this machine);
#   3. runs a tiny training sweep (2 arms x 2 seeds on the corridor) as a 4-task array, collects
#      Table 2 and the learning-curve plot, and compares them and every checkpoint with
#      `shopfloor experiment` run locally, byte for byte.
# It stops the daemons it started, also on failure, and prints each phase's wall time.
#
#   deploy/slurm/live_test.sh            # uses $SHOPFLOOR or $CARGO_TARGET_DIR/debug/shopfloor
#
# Where Slurm cannot be installed (not root, no apt-get, no package registry) it says so and
# exits 0 (SKIPPED); SHOPFLOOR_SLURM_REQUIRED=1 makes that a failure. Work files go to
# $SHOPFLOOR_SLURM_WORK (default /tmp/shopfloor-slurm-live), which is wiped at the start.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
helper=$repo/deploy/slurm/shopfloor-slurm
work=${SHOPFLOOR_SLURM_WORK:-/tmp/shopfloor-slurm-live}
export SHOPFLOOR=${SHOPFLOOR:-${CARGO_TARGET_DIR:-$repo/target}/debug/shopfloor}
export SHOPFLOOR_NO_PROGRESS=1
unset SHOPFLOOR_SLURM_FAIL_SHARDS

phase_names=()
phase_secs=()
t0=$(date +%s.%N)
phase_start=$t0
phase() { # ends the current phase (named $1)
    local now
    now=$(date +%s.%N)
    phase_names+=("$1")
    phase_secs+=("$(awk -v a="$phase_start" -v b="$now" 'BEGIN { printf "%.1f", b - a }')")
    echo "-- $1: ${phase_secs[-1]} s"
    phase_start=$now
}
report() {
    echo "== live Slurm test: wall time per phase"
    local i
    for i in "${!phase_names[@]}"; do printf '  %-44s %7s s\n' "${phase_names[$i]}" "${phase_secs[$i]}"; done
    printf '  %-44s %7s s\n' total "$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')"
}
fail() { echo "live Slurm test FAILED: $*" >&2; exit 1; }
skip() {
    if [[ ${SHOPFLOOR_SLURM_REQUIRED:-0} == 1 ]]; then fail "Slurm is required but: $*"; fi
    echo "live Slurm test SKIPPED: $*"
    exit 0
}

[[ -x $SHOPFLOOR ]] || fail "no shopfloor binary at $SHOPFLOOR (run cargo test --workspace first, or set SHOPFLOOR)"

echo "== install slurm-wlm and munge"
if ! command -v sbatch >/dev/null || ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v munged >/dev/null; then
    [[ $(id -u) == 0 ]] || skip "Slurm is not installed and installing it needs root"
    command -v apt-get >/dev/null || skip "Slurm is not installed and there is no apt-get"
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge; } >"${TMPDIR:-/tmp}/shopfloor-slurm-apt.log" 2>&1; then
        tail -n 5 "${TMPDIR:-/tmp}/shopfloor-slurm-apt.log" >&2
        skip "apt-get install slurm-wlm munge failed (log: ${TMPDIR:-/tmp}/shopfloor-slurm-apt.log)"
    fi
fi
[[ $(id -u) == 0 ]] || skip "starting slurmd on localhost needs root"
phase "install"

echo "== start munged, slurmctld, slurmd (private config in $work/etc)"
etc=$work/etc
run=$work/run
stop_daemons() {
    local f pid
    for f in "$run/slurmd.pid" "$run/slurmctld.pid" "$run/munged.pid"; do
        [[ -f $f ]] || continue
        pid=$(<"$f")
        if [[ $pid =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null; then
            kill "$pid"
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        fi
        rm -f "$f"
    done
}
cleanup() {
    local rc=$?
    if [[ -f $etc/slurm.conf ]] && command -v scancel >/dev/null; then
        SLURM_CONF=$etc/slurm.conf scancel --quiet --user="$(id -un)" 2>/dev/null || true
    fi
    stop_daemons
    report
    exit "$rc"
}
# A previous run that was killed may have left its daemons behind.
stop_daemons
trap cleanup EXIT
trap "exit 130" INT TERM
rm -rf "$work"
mkdir -p "$etc" "$run" "$work/state" "$work/spool" "$work/log"

if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    mkdir -p /run/munge /var/lib/munge /var/log/munge /etc/munge
    [[ -f /etc/munge/munge.key ]] || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
    chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
    chmod 400 /etc/munge/munge.key
    su -s /bin/sh munge -c /usr/sbin/munged
    for _ in $(seq 50); do [[ -s /run/munge/munged.pid ]] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$run/munged.pid"
    munge -n | unmunge >/dev/null || fail "munged does not answer"
fi

host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
# MinJobAge=2 (the least slurmctld takes) makes `sbatch --wait` poll every 2 s instead of
# backing off to 32 s. Private ports keep clear of a system Slurm.
cat >"$etc/slurm.conf" <<EOF
ClusterName=shopfloor-live
SlurmctldHost=$host
SlurmctldPort=6917
SlurmdPort=6918
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$run/slurmctld.pid
SlurmdPidFile=$run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=2
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$etc/slurm.conf
/usr/sbin/slurmctld
/usr/sbin/slurmd
for _ in $(seq 100); do
    [[ $(sinfo -h -n "$host" -o %t 2>/dev/null) == idle ]] && break
    sleep 0.2
done
[[ $(sinfo -h -n "$host" -o %t 2>/dev/null) == idle ]] ||
    fail "the node did not become idle: $(sinfo 2>&1); logs in $work/log"
sinfo
phase "start the cluster"

cmp_files() { # DIR_A DIR_B FILE...: byte-identical files, or fail
    local a=$1 b=$2 f; shift 2
    for f in "$@"; do
        cmp "$a/$f" "$b/$f" || fail "$a/$f and $b/$f differ"
    done
    echo "identical: $* ($a = $b)"
}

echo "== evaluation: single-machine reference run"
cat >"$work/eval.ron" <<'EOF'
// A small evaluation for the live Slurm test: 24 episodes over two arms.
(
    name: "slurm_live",
    seeds: Range(start: 0, end: 12),
    arms: [
        (name: "scripted", scenario: "corridor", policy: "scripted"),
        (name: "random", scenario: "corridor", policy: "random"),
    ],
    plots: (trajectories: 0),
)
EOF
"$SHOPFLOOR" eval "$work/eval.ron" --jobs 1 --out "$work/eval-local" --no-plots >/dev/null
phase "eval: local run (1 job)"

echo "== evaluation: 4-task array, shard 2 fails on purpose"
rc=0
out=$(SHOPFLOOR_SLURM_FAIL_SHARDS=2 "$helper" submit eval "$work/eval.ron" --shards 4 --cpus 1 \
    --out "$work/eval-array" --wait 2>&1) || rc=$?
echo "$out"
[[ $rc == 1 ]] || fail "a failed shard should make submit --wait exit 1, it exited $rc"
grep -q "shard 2: FAILED (exit code 3), log $work/eval-array/logs/shard-2.out" <<<"$out" ||
    fail "the failed shard is not reported with its index and log path"
grep -q "fails on purpose" "$work/eval-array/logs/shard-2.out" || fail "shard 2's log does not say why it failed"
rc=0
"$helper" collect "$work/eval-array" --no-plots 2>"$work/collect.err" || rc=$?
cat "$work/collect.err"
[[ $rc == 1 ]] && grep -q "shard 2: FAILED" "$work/collect.err" ||
    fail "collect with a failed shard should refuse and name it (exit code $rc)"
phase "eval: 4-task array with a failing shard"

echo "== evaluation: resubmit the failed shard, merge, compare"
out=$("$helper" resubmit "$work/eval-array" --wait 2>&1) || fail "resubmit failed: $out"
echo "$out"
grep -q "resubmitted tasks 2 as job array" <<<"$out" || fail "resubmit should rerun shard 2 only"
"$helper" collect "$work/eval-array" --no-plots
phase "eval: resubmit shard 2 (--array=2)"
cmp_files "$work/eval-local" "$work/eval-array/merged" episodes.csv summary.json failures.csv
phase "eval: compare merged with local"

echo "== evaluation: speed-up of a 2-task array over 1 task (1 CPU each)"
cat >"$work/speed.ron" <<'EOF'
// The speed-up workload: 64 scripted episodes on the factory floor.
(
    name: "slurm_speed",
    seeds: Range(start: 0, end: 64),
    arms: [(name: "scripted", scenario: "factory", policy: "scripted")],
    plots: (trajectories: 0),
)
EOF
makespan() { # DIR: first task start to last task end, from the task logs
    cat "$1"/logs/shard-*.out | awk '/^task (started|ended) at/ { t = $4; if (min == "" || t < min) min = t; if (t > max) max = t }
        END { printf "%.1f", max - min }'
}
declare -A wall
for n in 1 2; do
    s=$(date +%s.%N)
    "$helper" submit eval "$work/speed.ron" --shards "$n" --cpus 1 --out "$work/speed-$n" --wait >/dev/null
    wall[$n]=$(awk -v a="$s" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    echo "$n-task array: ${wall[$n]} s from submission to sbatch --wait returning, $(makespan "$work/speed-$n") s from the first task's start to the last one's end"
done
"$helper" collect "$work/speed-2" --no-plots >/dev/null
"$helper" collect "$work/speed-1" --no-plots >/dev/null
cmp_files "$work/speed-1/merged" "$work/speed-2/merged" episodes.csv summary.json
echo "load average while measuring: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) CPUs"
echo "speed-up of 2 tasks over 1: $(awk -v a="${wall[1]}" -v b="${wall[2]}" 'BEGIN { printf "%.2f", a / b }') (submission to return), $(awk -v a="$(makespan "$work/speed-1")" -v b="$(makespan "$work/speed-2")" 'BEGIN { printf "%.2f", a / b }') (task makespan)"
phase "eval: 1-task and 2-task arrays (speed-up)"

echo "== training sweep: 2 arms x 2 seeds on the corridor"
cat >"$work/sweep.ron" <<'EOF'
// A tiny training sweep for the live Slurm test: DDQN and DQN with late fusion, two seeds each,
// a few hundred steps on the corridor (vector observation only).
(
    name: "slurm_sweep",
    scenario: "corridor",
    seeds: [0, 1],
    arms: [
        (label: "Late Fusion DDQN", fusion: "late", algo: Ddqn),
        (label: "Late Fusion DQN", fusion: "late", algo: Dqn),
    ],
    train: (
        total_steps: 400,
        network: (hidden: 32, vector_hidden: 16),
        learning_starts: 100,
        train_freq: 2,
        replay_capacity: 2000,
        target_update: Hard(period: 50),
        exploration: (start: 1.0, end: 0.1, decay_steps: 300, shape: Linear),
        eval: (every_steps: 200, episodes: 2, seed: 77, final_episodes: 4),
        checkpoint_every: 200,
    ),
)
EOF
"$SHOPFLOOR" experiment "$work/sweep.ron" --out "$work/sweep-local" >/dev/null
phase "train: local run of the 4 cells"

"$helper" submit train "$work/sweep.ron" --out "$work/sweep-array" --wait
"$helper" collect "$work/sweep-array"
phase "train: 4-task array and collect"
cmp_files "$work/sweep-local" "$work/sweep-array" slurm_sweep.md slurm_sweep_learning_curves.png
while read -r _ cell _; do
    cmp_files "$work/sweep-local/$cell" "$work/sweep-array/$cell" checkpoint.safetensors episodes.csv
done < <("$SHOPFLOOR" experiment "$work/sweep.ron" --list)
phase "train: compare with local"

echo "live Slurm test PASSED"
