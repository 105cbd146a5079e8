#!/usr/bin/env bash
# A `convpipe sweep` as a Slurm job array: submit one part per task, wait, merge the parts,
# resubmit only the tasks that failed, merge again.
#
#   tools/slurm/sweep-array.sh [-p PARTITION] [--retries R] [--plot FILE] \
#       CONVPIPE SCENE TASKS CPUS OUT [SWEEP-OPTION...]
#
#   CONVPIPE       the convpipe binary (every node must see it at this path)
#   SCENE          the scene file
#   TASKS          array tasks, one part of the sweep each (`--array=1-TASKS`)
#   CPUS           cores per task (`--cpus-per-task`; the task's `--jobs` and
#                  RAYON_NUM_THREADS)
#   OUT            output directory, on a file system every node sees:
#                  OUT/parts/part-K.csv    part K of TASKS (`sweep --shard`)
#                  OUT/status/task-K.rc    task K's exit code, once convpipe has exited
#                  OUT/logs/task-K.N.out   task K's output, attempt N (0 = first)
#                  OUT/sweep.csv           the merged table
#                  OUT/job                 the array job id while it runs
#   SWEEP-OPTION   the rest of the `convpipe sweep` command line: `--vary KEY=VALUES`...,
#                  `--hw`, `--width`, `--height`, `--cost-model`, `--cost` (not `--csv`,
#                  `--shard`, `--jobs`, `--resume`: the script sets them; a resubmitted
#                  task resumes the rows its part already holds)
#
#   -p PARTITION   the partition (default: the cluster's default one); other sbatch
#                  options through sbatch's environment (SBATCH_TIMELIMIT, SBATCH_ACCOUNT,
#                  SBATCH_MEM_PER_NODE, ...)
#   --retries R    resubmissions of failed tasks (default 2)
#   --plot FILE    the merged table's plots
#
# Tasks run in the current directory, so relative paths in the options work. A task is
# done when its exit code is 0 and its part holds exactly its points (K-1, K-1+TASKS, ...);
# every other task is submitted again, except after exit code 2 (bad input: the same input
# fails the same way, the script stops and shows the error). Done tasks are kept: run the
# same command again to resume an interrupted sweep; OUT/sweep.args guards against mixing
# the parts of two different sweeps. Exit 0 when every part is in OUT/sweep.csv.
# No accounting (sacct) is needed: the exit-code files and the parts are the record.
# Without SLURM_CONF and /etc/slurm/slurm.conf, the cluster of tools/slurm/local-cluster.sh
# is used when it runs.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
task_script=$here/sweep-task.sbatch
say() { echo "sweep-array: $*" >&2; }
fail() {
    say "$*"
    exit 1
}
usage="usage: $0 [-p PARTITION] [--retries R] [--plot FILE] CONVPIPE SCENE TASKS CPUS OUT [SWEEP-OPTION...]"

partition=() retries=2 plot=()
while (($#)); do
    case $1 in
    -p | --partition) partition=(--partition "${2:?$usage}") && shift 2 ;;
    --retries) retries=${2:?$usage} && shift 2 ;;
    --plot) plot=(--plot "${2:?$usage}") && shift 2 ;;
    -h | --help) sed -n '2,/^set /p' "$0" | sed '$d; s/^# \{0,1\}//' && exit 0 ;;
    --) shift && break ;;
    -*) fail "unknown option $1; $usage" ;;
    *) break ;;
    esac
done
(($# >= 5)) || fail "$usage"
convpipe=$1 scene=$2 tasks=$3 cpus=$4 out=$5
shift 5
sweep_opts=("$@")

[[ -x $convpipe ]] || fail "$convpipe: not an executable; give the convpipe binary"
[[ -f $scene ]] || fail "$scene: no such scene file"
[[ $tasks =~ ^[1-9][0-9]*$ ]] || fail "TASKS: expected a positive count, got '$tasks'"
[[ $cpus =~ ^[1-9][0-9]*$ ]] || fail "CPUS: expected a positive count, got '$cpus'"
[[ $retries =~ ^[0-9]+$ ]] || fail "--retries: expected a count, got '$retries'"
for o in "${sweep_opts[@]}"; do
    case $o in
    --csv | --csv=* | --shard | --shard=* | --jobs | --jobs=* | --plot | --plot=* | --resume)
        fail "$o: set by the script (the parts go to OUT/parts; --plot is the script's own option)"
        ;;
    esac
done
# The cluster tools/slurm/local-cluster.sh runs, when no other is configured.
local_conf=${CONVPIPE_SLURM_DIR:-/tmp/convpipe-slurm}/slurm.conf
if [[ -z ${SLURM_CONF:-} && ! -e /etc/slurm/slurm.conf && -e $local_conf ]]; then
    export SLURM_CONF=$local_conf
fi
if ! command -v sbatch >/dev/null 2>&1 || ! command -v squeue >/dev/null 2>&1; then
    fail "sbatch/squeue not found; on this machine start tools/slurm/local-cluster.sh and export SLURM_CONF"
fi
convpipe=$(cd "$(dirname "$convpipe")" && pwd)/$(basename "$convpipe")
mkdir -p "$out/parts" "$out/status" "$out/logs" || fail "cannot create $out"
out=$(cd "$out" && pwd)

# Parts of another sweep in OUT would merge into a table of neither.
args_now=$(printf '%q ' "$convpipe" "$scene" "$tasks" "${sweep_opts[@]}")
if [[ -s $out/sweep.args ]]; then
    [[ $(<"$out/sweep.args") == "$args_now" ]] ||
        fail "$out holds parts of another sweep ($out/sweep.args); remove it or choose another OUT"
else
    echo "$args_now" >"$out/sweep.args"
fi

# Whether task K is done: exit code 0 and its part holds exactly points K-1, K-1+TASKS...
# (the part of a sweep of P points has ceil((P-K+1)/TASKS) rows; P is checked once all
# parts are in, see complete()).
task_done() { # K
    local k=$1
    [[ $(cat "$out/status/task-$k.rc" 2>/dev/null) == 0 ]] || return 1
    [[ -s $out/parts/part-$k.csv ]] || return 1
    awk -F, -v k="$k" -v n="$tasks" \
        'NR == 1 { ok = ($1 == "point"); next } { if ($1 != k - 1 + (NR - 2) * n) ok = 0 }
         END { exit !ok }' "$out/parts/part-$k.csv"
}

# Every part in, and the row counts those of one sweep of sum(rows) points.
complete() {
    local k rows total=0
    for ((k = 1; k <= tasks; k++)); do
        task_done "$k" || return 1
        rows=$(($(wc -l <"$out/parts/part-$k.csv") - 1))
        total=$((total + rows))
    done
    for ((k = 1; k <= tasks; k++)); do
        rows=$(($(wc -l <"$out/parts/part-$k.csv") - 1))
        ((rows == (total - k + tasks) / tasks)) || return 1
    done
}

# The tasks still to run.
todo() {
    local k list=()
    for ((k = 1; k <= tasks; k++)); do
        task_done "$k" || list+=("$k")
    done
    echo "${list[*]}"
}

# Tasks as an --array list: 1-TASKS for all of them (then `--shard auto` works), else K,K...
array_spec() { # K...
    (($# == tasks)) && echo "1-$tasks" && return
    local IFS=,
    echo "$*"
}

# Wait until the job has left the queue (squeue shows nothing, or no longer knows it).
wait_job() { # JOBID
    local s errors=0
    while :; do
        if s=$(squeue -h -j "$1" -o %i 2>&1); then
            [[ -z $s ]] && return 0
            errors=0
        else
            [[ $s == *"Invalid job id"* ]] && return 0
            ((++errors < 30)) || fail "squeue keeps failing ($s); job $1 may still run"
        fi
        sleep 1
    done
}
# Interrupted (^C, kill): cancel the array rather than leave it running unwatched. A hangup
# leaves it running; the next run of the same command waits for it (OUT/job).
job=""
trap '[[ -n $job ]] && scancel "$job" 2>/dev/null && rm -f "$out/job"; say "interrupted; cancelled job $job"; exit 130' INT TERM
if [[ -s $out/job ]]; then
    job=$(<"$out/job")
    if [[ -n $(squeue -h -j "$job" -o %i 2>/dev/null) ]]; then
        say "job $job of an earlier run of this sweep is still queued; waiting for it"
        wait_job "$job"
    fi
    job=""
    rm -f "$out/job"
fi

merge() {
    local parts=("$out"/parts/part-*.csv)
    [[ -e ${parts[0]} ]] || return 1
    "$convpipe" merge "${parts[@]}" -o "$out/sweep.csv" "${plot[@]}" >&2
}

merged=1
for ((attempt = 0; attempt <= retries; attempt++)); do
    read -ra left <<<"$(todo)"
    ((${#left[@]})) || break
    spec=$(array_spec "${left[@]}")
    if ((attempt > 0)); then
        # Bad input fails every time: show it instead of resubmitting.
        for k in "${left[@]}"; do
            if [[ $(cat "$out/status/task-$k.rc" 2>/dev/null) == 2 ]]; then
                fail "task $k: bad input: $(grep -m1 '^convpipe:' "$out"/logs/task-"$k".*.out 2>/dev/null | tail -n 1 | sed 's/^[^:]*\.out://'); see $out/logs"
            fi
        done
        say "resubmitting task(s) $spec (attempt $attempt of $retries)"
    fi
    job=$(sbatch --parsable --array="$spec" --cpus-per-task="$cpus" "${partition[@]}" \
        --chdir="$PWD" --output="$out/logs/task-%a.$attempt.out" \
        "$task_script" "$convpipe" "$out" "$tasks" "$scene" "${sweep_opts[@]}" 2>&1) ||
        fail "sbatch failed: $job"
    job=${job%%;*}
    echo "$job" >"$out/job"
    say "submitted job $job: task(s) $spec of $tasks, $cpus CPU(s) each"
    wait_job "$job"
    job=""
    rm -f "$out/job"
    merge
    merged=$?
done

read -ra left <<<"$(todo)"
((${#left[@]} == 0)) ||
    fail "task(s) $(array_spec "${left[@]}") failed after $retries resubmission(s); see $out/logs and $out/status"
complete || fail "the parts in $out/parts do not add up to one sweep of $tasks parts; remove $out and run again"
((merged == 0)) || merge || fail "merge failed; see the message above"
say "all $tasks parts merged into $out/sweep.csv"
