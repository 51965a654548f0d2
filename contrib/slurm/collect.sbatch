#!/bin/bash
# After the array: fold the attempts into STUDY/study.json and build the
# report (STUDY/report.md, report.html, report.json).
#
#   sbatch --dependency=afterany:ARRAY_JOB_ID contrib/slurm/collect.sbatch STUDY
#
#SBATCH --job-name=cliplab-collect
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --output=cliplab-collect-%j.out

set -u
STUDY=${1:?usage: sbatch --dependency=afterany:JOB collect.sbatch STUDY_FOLDER}
HOST_BIN=${CLIPLAB_HOST:-${SLURM_SUBMIT_DIR:-.}/target/release/host}
exec "$HOST_BIN" compare collect "$STUDY"
