#!/bin/bash
# One cell of a planned cliplab study per array task.
#
#   sbatch --array=0-$((N-1))%M contrib/slurm/cells.sbatch STUDY
#
# N is the row count `host compare ... --out STUDY --plan` prints (the rows of
# STUDY/plan.tsv), M the most tasks at a time. STUDY must be on a folder every
# node sees (NFS, Lustre, BeeGFS, ...), and so must the host binary and the
# plugins, at the same paths. Set CLIPLAB_HOST to the host binary (default:
# target/release/host of the folder you submit from).
#
# 120 s before the time limit (and on `scancel --signal=TERM --batch`), Slurm
# sends TERM to this script; it passes it on, the trainer saves a checkpoint
# and exits with 75, and the task requeues itself: the next run of the task
# resumes the checkpoint. Preemption with PreemptMode=REQUEUE works the same.
#
# The cpu preset trains on 2 CPUs. For the paper preset on a GPU, add
#   #SBATCH --gres=gpu:1
# (and a build of host with a GPU backend; see the README).
#
#SBATCH --job-name=cliplab-cells
#SBATCH --cpus-per-task=2
#SBATCH --ntasks=1
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
#SBATCH --open-mode=append
#SBATCH --output=cliplab-cells-%A_%a.out

set -u
STUDY=${1:?usage: sbatch --array=0-N%M cells.sbatch STUDY_FOLDER}
HOST_BIN=${CLIPLAB_HOST:-${SLURM_SUBMIT_DIR:-.}/target/release/host}
TASK="${SLURM_ARRAY_JOB_ID:?not an array task: submit with --array}_${SLURM_ARRAY_TASK_ID}"

echo "cliplab: task $TASK (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname)"
"$HOST_BIN" compare run-cell "$STUDY" --index "$SLURM_ARRAY_TASK_ID" &
child=$!
got_term=0
trap 'got_term=1; kill -TERM "$child" 2>/dev/null' TERM
wait "$child"
rc=$?
# A trapped TERM ends the first wait early; the second gets run-cell's status.
if [ "$got_term" = 1 ]; then
  wait "$child"
  rc=$?
fi
if [ "$rc" = 75 ]; then
  echo "cliplab: checkpoint saved; requeueing $TASK"
  scontrol requeue "$TASK"
fi
exit "$rc"
