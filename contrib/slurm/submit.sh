#!/bin/bash
# Submits a planned study: the array of its plan.tsv rows, then the collect
# job after it. Prints the two job ids.
#
#   contrib/slurm/submit.sh STUDY [MAX_AT_ONCE] [extra sbatch options...]
set -euo pipefail
STUDY=${1:?usage: submit.sh STUDY [MAX_AT_ONCE] [sbatch options...]}
MAX=${2:-16}
shift $(( $# >= 2 ? 2 : 1 ))
HERE=$(cd "$(dirname "$0")" && pwd)
ROWS=$(( $(wc -l < "$STUDY/plan.tsv") - 1 ))
if [ "$ROWS" -le 0 ]; then
  echo "nothing to run in $STUDY/plan.tsv: plan the study first (host compare ... --plan)" >&2
  exit 1
fi
ARRAY=$(sbatch --parsable "$@" --array="0-$((ROWS - 1))%$MAX" "$HERE/cells.sbatch" "$STUDY")
ARRAY=${ARRAY%%;*}
COLLECT=$(sbatch --parsable --dependency="afterany:$ARRAY" "$HERE/collect.sbatch" "$STUDY")
echo "array $ARRAY ($ROWS cells, $MAX at a time), collect $COLLECT"
