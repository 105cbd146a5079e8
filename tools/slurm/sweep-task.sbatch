#!/bin/bash
# One part of a `convpipe sweep`, run as a task of a Slurm job array.
# tools/slurm/sweep-array.sh submits it, waits, resubmits the tasks that failed and merges:
#
#   sbatch --array=1-N --cpus-per-task=C --chdir=DIR \
#       sweep-task.sbatch CONVPIPE OUT N SCENE [SWEEP-OPTION...]
#
# Task K runs part K of N into OUT/parts/part-K.csv and, once `convpipe` has exited,
# records its exit code in OUT/status/task-K.rc. A task that was killed (scancel, time
# limit, node failure) leaves no exit code, and the driver runs it again, resuming the rows
# its part already holds (`sweep --resume`). In the array of
# all N tasks the part comes from the scheduler (`--shard auto`); a resubmission of some
# of them is a smaller array whose own count is not N, so it names the part (`--shard K/N`).
#SBATCH --job-name=convpipe-sweep
set -uo pipefail

if (($# < 4)); then
    echo "sweep-task.sbatch: usage: sbatch --array=1-N $0 CONVPIPE OUT N SCENE [SWEEP-OPTION...]" >&2
    exit 2
fi
convpipe=$1 out=$2 parts=$3
shift 3
id=${SLURM_ARRAY_TASK_ID:?not a job array task (submit with sbatch --array=1-N)}
cpus=${SLURM_CPUS_PER_TASK:-1}

# The cores Slurm gave the task: one rayon thread per allocated CPU, not per core of the
# node, and as many points at once.
export RAYON_NUM_THREADS=$cpus
if [[ ${SLURM_ARRAY_TASK_COUNT:-} == "$parts" ]]; then
    shard=auto
else
    shard=$id/$parts
fi

rc_file=$out/status/task-$id.rc
mkdir -p "$out/parts" "$out/status"
# A part left by an earlier attempt (killed, failed) keeps the rows it has: `--resume`
# computes only the points it lacks.
rm -f "$rc_file"
echo "task $id of $parts (${SLURM_ARRAY_JOB_ID:-?}_$id) on $(hostname): $cpus CPU(s), --shard $shard" >&2
TIMEFORMAT="task $id: %R s wall, %U s user, %S s system"
time "$convpipe" sweep "$@" --shard "$shard" --jobs "$cpus" --csv "$out/parts/part-$id.csv" --resume
rc=$?
echo "$rc" >"$rc_file.tmp" && mv "$rc_file.tmp" "$rc_file"
exit "$rc"
