#!/usr/bin/env bash
# `./run cluster-test`: the cluster path of docs/cluster.md run on a real Slurm.
#
# Installs Debian's slurm-wlm and munge when they are missing, starts a one-node cluster on
# this machine (munged, slurmctld and slurmd on localhost, scripts/cluster/slurm.conf.in
# filled in with this machine's host name, CPUs and memory; every state, log and pid file in
# one temporary directory), then:
#   1. runs scripts/cluster/campaign.toml unsharded;
#   2. submits it as the job array of docs/cluster.md (scripts/cluster/campaign.sh, 4 shards),
#      merges the shards with `ftc merge` and compares trials.jsonl with the unsharded one;
#   3. submits the array again, cancels one task once it has written some but not all of its
#      records, resubmits that task with the same --out and --shard, merges, and compares
#      trials.jsonl again;
#   4. flies shard 1 again on riccati's portable path (RICCATI_PORTABLE=1, as a CPU of another
#      generation would) and shard 2 on the AVX-512 kernels (RICCATI_SIMD=avx512, where the
#      CPU has them), merges them with the shards of step 2, and checks the same bytes.
# It prints one line per check, stops its daemons by their pid files on every exit (trap),
# and exits non-zero on the first failure, printing the logs that explain it.
#
# Runs as root (the daemons and the package install need it). Environment:
#   FTC_CLUSTER_DIR   the temporary directory (default /tmp/ftc-cluster-test); emptied first
#   FTC_CLUSTER_PORT  slurmctld's port, slurmd's is the next one (default 16817)
set -Eeuo pipefail
# A command that fails outside a check says which one it was (the EXIT trap then prints the
# daemons' logs and stops them).
trap 'echo "cluster-test: FAILED: line $LINENO: $BASH_COMMAND (exit $?)" >&2' ERR
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
started=$SECONDS

say() { echo "cluster-test: $*"; }
fail() {
    echo "cluster-test: FAILED: $*" >&2
    exit 1
}
ok() { echo "ok: $*"; }

# Waits up to $1 seconds for the command that follows to succeed, polling every 0.1 s.
wait_for() {
    local limit=$1
    shift
    local deadline=$((SECONDS + limit))
    until "$@" >/dev/null 2>&1; do
        [ "$SECONDS" -lt "$deadline" ] || return 1
        sleep 0.1
    done
}

# ---- 1. packages ---------------------------------------------------------------------------
installed() { [ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null)" = "install ok installed" ]; }
missing=()
for p in slurm-wlm munge; do
    installed "$p" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    [ "$(id -u)" = 0 ] || fail "needs root to install ${missing[*]} (run: sudo apt-get install -y ${missing[*]}) and to start the daemons"
    say "installing ${missing[*]}"
    t=$SECONDS
    apt_log=$(mktemp)
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        --no-install-recommends "${missing[@]}"; } </dev/null >"$apt_log" 2>&1 \
        || { cat "$apt_log" >&2; rm -f "$apt_log"; fail "apt-get could not install ${missing[*]}"; }
    rm -f "$apt_log"
    say "installed ${missing[*]} in $((SECONDS - t)) s"
fi
[ "$(id -u)" = 0 ] || fail "the one-node cluster runs its daemons as root: run as root"
for c in munged slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
    command -v "$c" >/dev/null || fail "$c is not on PATH after installing slurm-wlm and munge"
done

# ---- 2. the one-node cluster ----------------------------------------------------------------
DIR=${FTC_CLUSTER_DIR:-/tmp/ftc-cluster-test}
STATE=$DIR/state
PORT=${FTC_CLUSTER_PORT:-16817}
MARK=.ftc-cluster-test

# Stops the daemon whose pid file is $1 (if the process it names is that daemon $2): TERM,
# then KILL after 10 s.
stop_daemon() {
    local pidfile=$1 name=$2 pid
    [ -s "$pidfile" ] || return 0
    pid=$(cat "$pidfile")
    # A pid file of a daemon that died names a pid another process may have by now.
    if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ]; then
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 50); do
            [ -e "/proc/$pid" ] || break
            sleep 0.2
        done
        if [ -e "/proc/$pid" ]; then
            say "$name (pid $pid) did not stop in 10 s: killing it"
            kill -KILL "$pid" 2>/dev/null || true
        fi
    fi
    rm -f "$pidfile"
}
stop_all() {
    stop_daemon "$STATE/slurmd.pid" slurmd
    stop_daemon "$STATE/slurmctld.pid" slurmctld
    stop_daemon "$STATE/munge/munged.pid" munged
}
# Cancels the jobs still queued or running (a failed wait, or a run killed before its trap
# ran), so that no task is left writing into $DIR, then stops the daemons. Only this
# cluster's jobs: its own slurm.conf, and only while its slurmctld runs.
cleanup() {
    if [ "$(cat "/proc/$(cat "$STATE/slurmctld.pid" 2>/dev/null)/comm" 2>/dev/null)" = slurmctld ]; then
        export SLURM_CONF=$STATE/slurm.conf
        if [ -n "$(squeue -h 2>/dev/null)" ]; then
            say "cancelling the jobs left in the queue: $(squeue -h -o %i | tr '\n' ' ')"
            scancel --quiet --user=root 2>/dev/null || true
            no_jobs() { [ -z "$(squeue -h 2>/dev/null)" ]; }
            wait_for 15 no_jobs || echo "cluster-test: jobs still listed after scancel: $(squeue -h 2>&1)" >&2
        fi
    fi
    stop_all
}
show_log() {
    [ -s "$1" ] || { echo "--- $1: empty or missing" >&2; return 0; }
    echo "--- last lines of $1:" >&2
    tail -n 40 "$1" >&2
}
on_exit() {
    local rc=$?
    trap - EXIT
    if [ "$rc" != 0 ] && [ -d "$STATE" ]; then
        # What each daemon printed before it went to the background, then its log.
        for f in "$STATE"/munged.out "$STATE"/munge/munged.log "$STATE"/slurmctld.out \
            "$STATE"/slurmctld.log "$STATE"/slurmd.out "$STATE"/slurmd.log; do
            show_log "$f"
        done
        echo "cluster-test: the state, logs and results are in $DIR" >&2
    fi
    cleanup
    [ "$rc" != 0 ] || rm -rf "$DIR"
    exit "$rc"
}

# A directory left by an earlier run (killed before its trap ran) may still have daemons
# and jobs: cancel the jobs, stop the daemons by their pid files, then start from an empty
# directory. Only a directory this script made (it holds $MARK) is emptied.
if [ -e "$DIR" ]; then
    [ -e "$DIR/$MARK" ] || fail "FTC_CLUSTER_DIR=$DIR exists and was not made by this script: remove it or choose another"
    cleanup
    rm -rf "$DIR"
fi
trap on_exit EXIT
mkdir -p "$STATE/munge" "$STATE/slurmctld" "$STATE/slurmd" "$DIR/logs"
touch "$DIR/$MARK"
# munged wants its socket's directory reachable by every user and its files not writable by
# group or others.
chmod 0755 "$DIR" "$STATE" "$STATE/munge"

# Munge: a fresh key and a daemon of our own on our own socket. What a daemon prints before
# it goes to the background goes to a file in $STATE (shown on failure), so that no daemon
# holds the caller's stdout open.
MUNGE_SOCKET=$STATE/munge/munge.socket
dd if=/dev/urandom of="$STATE/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$STATE/munge/munge.key"
munged --key-file="$STATE/munge/munge.key" --socket="$MUNGE_SOCKET" \
    --pid-file="$STATE/munge/munged.pid" --log-file="$STATE/munge/munged.log" \
    --seed-file="$STATE/munge/munged.seed" </dev/null >"$STATE/munged.out" 2>&1 \
    || fail "munged did not start (exit $?)"
munge_works() { munge -n -S "$MUNGE_SOCKET" | unmunge -S "$MUNGE_SOCKET"; }
wait_for 20 munge_works || fail "munged does not answer on $MUNGE_SOCKET after 20 s"
ok "munged answers on its socket (a credential encoded and decoded)"

# The node as slurmd sees it; the file overrides the hardware (SlurmdParameters), so a
# figure slurmd cannot read falls back to what the kernel says.
HOST=$(hostname -s)
hw=$(slurmd -C 2>/dev/null | head -n 1 || true)
CPUS=$(sed -n 's/.* CPUs=\([0-9]*\).*/\1/p' <<<"$hw")
MEMORY=$(sed -n 's/.* RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
[ -n "$CPUS" ] || CPUS=$(nproc)
[ -n "$MEMORY" ] || MEMORY=$(($(sed -n 's/^MemTotal: *\([0-9]*\) kB/\1/p' /proc/meminfo) / 1024))
export SLURM_CONF=$STATE/slurm.conf
sed -e "s|@HOST@|$HOST|g" -e "s|@CPUS@|$CPUS|g" -e "s|@MEMORY@|$MEMORY|g" \
    -e "s|@CTLD_PORT@|$PORT|g" -e "s|@SLURMD_PORT@|$((PORT + 1))|g" -e "s|@STATE@|$STATE|g" \
    scripts/cluster/slurm.conf.in >"$SLURM_CONF"
if grep -n '@[A-Z_]*@' "$SLURM_CONF" >&2; then fail "$SLURM_CONF has unfilled fields"; fi

slurmctld -f "$SLURM_CONF" -c </dev/null >"$STATE/slurmctld.out" 2>&1 || fail "slurmctld did not start (exit $?)"
wait_for 30 scontrol ping || fail "slurmctld does not answer scontrol ping after 30 s"
ok "slurmctld answers on $HOST:$PORT ($(sinfo --version))"
slurmd -f "$SLURM_CONF" -N "$HOST" </dev/null >"$STATE/slurmd.out" 2>&1 || fail "slurmd did not start (exit $?)"
node_idle() { [ "$(sinfo -h -n "$HOST" -o %T)" = idle ]; }
wait_for 60 node_idle || fail "node $HOST is not idle after 60 s (sinfo says: $(sinfo -h -n "$HOST" -o '%T %E' 2>&1))"
ok "node $HOST idle with $CPUS CPUs and $MEMORY MB (sinfo)"

# ---- 3. the campaign, unsharded and as a job array ------------------------------------------
# The release ftc as `./run test` builds it (`cargo test --workspace --release`): `cargo build
# --release --bin ftc` resolves features without the dev-dependencies (criterion turns on
# serde's `alloc`), so after `./run test` it would compile every crate again; this build is a
# no-op there and leaves that binary in target/release/ftc.
t=$SECONDS
cargo test --workspace --release --quiet --no-run
say "built the release ftc in $((SECONDS - t)) s"
export PATH=$ROOT/target/release:$PATH
SCENARIO=scripts/cluster/campaign.toml
SHARDS=4
ftc check "$SCENARIO" >/dev/null || fail "ftc check $SCENARIO"
t=$SECONDS
ftc run "$SCENARIO" --out "$DIR/unsharded" >"$DIR/logs/unsharded.txt" 2>&1 \
    || { cat "$DIR/logs/unsharded.txt" >&2; fail "the unsharded run failed"; }
TOTAL=$(wc -l <"$DIR/unsharded/trials.jsonl")
PER_SHARD=$((TOTAL / SHARDS))
[ $((PER_SHARD * SHARDS)) = "$TOTAL" ] || fail "$TOTAL trials do not split into $SHARDS equal shards"
say "unsharded run: $TOTAL flights in $((SECONDS - t)) s"

# Submits scripts/cluster/campaign.sh with the shards in $1 and prints the job id; the other
# arguments go to sbatch.
submit() {
    local results=$1
    shift
    FTC_CLUSTER_RESULTS=$results sbatch --parsable --chdir="$ROOT" \
        --output="$DIR/logs/slurm-%A_%a.out" "$@" scripts/cluster/campaign.sh
}
# The state of each array task of job $1, one "TASK STATE EXITCODE" line each, sorted.
task_states() {
    scontrol -o show job "$1" | tr ' ' '\n' | awk -F= '
        $1 == "ArrayTaskId" { t = $2 } $1 == "JobState" { s = $2 }
        $1 == "ExitCode" { print t, s, $2 }' | sort -n
}
# Waits (bounded) until no task of job $1 is pending or running.
wait_job() {
    local job=$1 limit=$2
    # Done only on an answer that lists nothing: a squeue that fails (slurmctld busy for a
    # moment) prints nothing too, and must not count as "no task left".
    job_done() {
        local queued
        queued=$(squeue -h -j "$job" 2>/dev/null) || return 1
        [ -z "$queued" ]
    }
    wait_for "$limit" job_done || {
        squeue -j "$job" >&2 || true
        fail "job $job still has tasks queued or running after $limit s"
    }
}
# Fails unless the task states of job $1 match the lines $2 (a glob pattern).
# slurmctld may record a task's end a moment after squeue stops listing it, so the states
# are read again for up to 10 s before they count as wrong.
expect_states() {
    local job=$1 want=$2 got
    # shellcheck disable=SC2053 # $want is a pattern
    states_match() { got=$(task_states "$job") && [[ $got == $want ]]; }
    local deadline=$((SECONDS + 10))
    until states_match; do
        if [ "$SECONDS" -ge "$deadline" ]; then
            for f in "$DIR"/logs/slurm-"$job"_*.out; do show_log "$f"; done
            fail "job $job did not end as expected (wanted: ${want//$'\n'/, }; got: ${got//$'\n'/, })"
        fi
        sleep 0.5
    done
}
merge_and_compare() {
    local results=$1 what=$2
    local shard_dirs=()
    for i in $(seq "$SHARDS"); do shard_dirs+=("$results/shard-$i"); done
    ftc merge "$SCENARIO" --out "$results/merged" "${shard_dirs[@]}" >"$DIR/logs/merge.txt" 2>&1 \
        || { cat "$DIR/logs/merge.txt" >&2; fail "ftc merge of $results failed"; }
    cmp "$DIR/unsharded/trials.jsonl" "$results/merged/trials.jsonl" >&2 \
        || fail "$what: merged trials.jsonl differs from the unsharded run's"
    ok "$what: ftc merge of the $SHARDS shards gives trials.jsonl byte-identical to the unsharded run ($TOTAL records, $(wc -c <"$results/merged/trials.jsonl") bytes, sha256 $(sha256sum "$results/merged/trials.jsonl" | cut -c1-16))"
}
completed() { for i in "$@"; do echo "$i COMPLETED 0:0"; done; }

t=$SECONDS
job=$(submit "$DIR/array")
wait_job "$job" 120
expect_states "$job" "$(completed $(seq "$SHARDS"))"
ok "sbatch --array=1-$SHARDS (job $job): $SHARDS tasks COMPLETED with exit code 0 in $((SECONDS - t)) s"
merge_and_compare "$DIR/array" "job array"

# ---- 4. one task cancelled mid-run, resubmitted ---------------------------------------------
# Task 2 runs on one CPU (--cpus-per-task=1, RAYON_NUM_THREADS=1) and writes its trials one
# line at a time, so between its first record and its last there are several flights'
# worth of time to cancel it in.
VICTIM=2
records() { [ -f "$1" ] && wc -l <"$1" || echo 0; }
victim_file=$DIR/cancel/shard-$VICTIM/trials.jsonl
job=$(submit "$DIR/cancel")
has_records() { [ "$(records "$victim_file")" -ge 1 ]; }
wait_for 60 has_records || fail "task ${job}_$VICTIM wrote no record in 60 s"
scancel "${job}_$VICTIM"
wait_job "$job" 120
left=$(records "$victim_file")
[ "$left" -ge 1 ] && [ "$left" -lt "$PER_SHARD" ] \
    || fail "task ${job}_$VICTIM was cancelled with $left of its $PER_SHARD records written: not mid-run"
# The exit code of a cancelled task is the signal that ended its script (SIGTERM, or SIGKILL
# after KillWait).
expect_states "$job" "$(for i in $(seq "$SHARDS"); do
    if [ "$i" = "$VICTIM" ]; then echo "$i CANCELLED 0:*"; else completed "$i"; fi
done)"
# What the kill left: whole lines, and the bytes of a line it cut short (if any).
cp "$victim_file" "$DIR/cancelled-trials.jsonl"
torn=$(($(wc -c <"$victim_file") - $(sed -n "1,${left}p" "$victim_file" | wc -c)))
ok "scancel ${job}_$VICTIM mid-run: the task CANCELLED with $left of its $PER_SHARD records in trials.jsonl (and $torn bytes of a torn line), the other tasks COMPLETED"
t=$SECONDS
again=$(submit "$DIR/cancel" --array="$VICTIM")
wait_job "$again" 120
expect_states "$again" "$(completed "$VICTIM")"
[ "$(records "$victim_file")" = "$PER_SHARD" ] || fail "the resumed shard holds $(records "$victim_file") of $PER_SHARD records"
# The records written before the kill are in the resumed shard as they were.
sed -n "1,${left}p" "$DIR/cancelled-trials.jsonl" | grep -Fxvf "$victim_file" >&2 \
    && fail "a record written before the cancel is not in the resumed shard as it was"
ok "sbatch --array=$VICTIM (job $again), same --out and --shard: the task resumed and COMPLETED in $((SECONDS - t)) s, $PER_SHARD records, the $left written before the cancel among them unchanged"
merge_and_compare "$DIR/cancel" "cancelled and resumed"

# ---- 5. shards on other code paths ---------------------------------------------------------
# A cluster mixes CPU generations: a shard flown where riccati takes another SIMD path must
# give the same bytes (a campaign plans in the reference arithmetic on every path).
# RICCATI_PORTABLE=1 stands for a CPU without AVX2, RICCATI_SIMD=avx512 for a node whose
# environment asks for the AVX-512 kernels (where this CPU has them).
flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
t=$SECONDS
mixed=$(submit "$DIR/mixed" --array=1 --export="ALL,RICCATI_PORTABLE=1")
wait_job "$mixed" 120
expect_states "$mixed" "$(completed 1)"
second="$DIR/array/shard-2"
paths="shard 1 on the portable path (job $mixed)"
if [[ " $flags " == *" avx512f "* ]]; then
    avx=$(submit "$DIR/mixed" --array=2 --export="ALL,RICCATI_SIMD=avx512")
    wait_job "$avx" 120
    expect_states "$avx" "$(completed 2)"
    second="$DIR/mixed/shard-2"
    paths="$paths, shard 2 on the avx512 path (job $avx)"
else
    say "this CPU lacks AVX-512F: no shard on the avx512 path"
fi
ftc merge "$SCENARIO" --out "$DIR/mixed/merged" "$DIR/mixed/shard-1" "$second" \
    "$DIR"/array/shard-{3..4} >"$DIR/logs/merge-mixed.txt" 2>&1 \
    || { cat "$DIR/logs/merge-mixed.txt" >&2; fail "ftc merge refused shards flown on other code paths"; }
cmp "$DIR/unsharded/trials.jsonl" "$DIR/mixed/merged/trials.jsonl" >&2 \
    || fail "shards flown on other code paths merged into a trials.jsonl that differs from the unsharded run's"
ok "$paths and shards 3-4 on the default path merge into trials.jsonl byte-identical to the unsharded run ($((SECONDS - t)) s)"

say "all checks passed in $((SECONDS - started)) s"
