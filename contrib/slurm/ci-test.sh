#!/bin/bash
# The shipped Slurm scripts on a real one-node Slurm cluster, made here from
# nothing: Debian's slurm packages, a munge key and a slurm.conf in a
# temporary folder, munged/slurmctld/slurmd started by hand (no systemd).
# A tiny study is planned and submitted as the README submits one (the
# cells as an array with `sbatch --parsable --array=0-$((N-1))%16`, then
# collect.sbatch with `--dependency=afterany:$ARRAY`, here also `--wait`),
# one task gets TERM while it trains and requeues itself, and the check is
# that it resumed its checkpoint and that the collected report's statistics
# equal a plain `host compare` of the same study.
#
# Needs root (the daemons run as root) and apt, or the packages installed.
# Run from the repository root after `cargo build --workspace --release`:
#   contrib/slurm/ci-test.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
HOST_BIN=$ROOT/target/release/host
[ -x "$HOST_BIN" ] || { echo "build first: cargo build --workspace --release" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "ci-test.sh starts slurmd and slurmctld as root: run it as root" >&2; exit 1; }

if ! command -v slurmd >/dev/null || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends slurmctld slurmd slurm-client munge
fi

T=$(mktemp -d /tmp/cliplab-slurm.XXXXXX)
PIDS=()
cleanup() {
  # Newest first: the sbatch waiter, then slurmd, slurmctld, munged.
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do kill "${PIDS[i]}" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  if [ "${KEEP:-0}" = 1 ]; then echo "kept $T"; else rm -rf "$T"; fi
}
trap cleanup EXIT
fail() {
  echo "ci-test.sh: $*" >&2
  for f in "$T"/*.log "$T"/cliplab-*.out; do
    [ -f "$f" ] && { echo "--- $f"; tail -25 "$f"; }
  done
  exit 1
}

# munge: a fresh key, its own socket.
mkdir -p "$T/munge" "$T/state" "$T/spool" "$T/work"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 700 "$T/munge"; chmod 400 "$T/munge/munge.key"
munged --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.sock" \
  --pid-file="$T/munge/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge/seed"
PIDS+=("$(cat "$T/munge/munged.pid")")

# slurm.conf: this node as it is (slurmd -C), no cgroups, no accounting.
NODE=$(hostname -s)
NODE_LINE=$(slurmd -C | head -1)
PORT_BASE=$(( 20000 + RANDOM % 20000 ))
cat > "$T/slurm.conf" <<CONF
ClusterName=cliplabci
SlurmctldHost=$NODE
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.sock
SlurmctldPort=$PORT_BASE
SlurmdPort=$(( PORT_BASE + 1 ))
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
SlurmdTimeout=60
$NODE_LINE State=UNKNOWN
PartitionName=ci Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -i >"$T/slurmctld.out" 2>&1 &
PIDS+=("$!")
slurmd -D >"$T/slurmd.out" 2>&1 &
PIDS+=("$!")
for _ in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' && break
  sleep 1
done
sinfo -h -o %T | grep -qE '^(idle|mixed|allocated)' || fail "the node never became idle: $(sinfo 2>&1)"
echo "slurm up: $(sinfo -h -o '%P %D %c %T')"

# The tiny study (4 cells, 7 to 8 s each on a loaded 2-core VM), planned twice: one run on
# Slurm, one plain `host compare` for the reference numbers.
STUDY_ARGS=(--objectives "$ROOT/target/release/libppo.so,$ROOT/target/release/libalr.so"
  --seeds 0..2 --n-pistons 15 --episodes 40 --preset cpu
  --set ppo.minibatch_size=32 --set ppo.epochs=1 --set model.hidden=8 --set model.layers=1
  --set rollout.n_envs=2 --set rollout.backend=local --set rollout.steps=32 --set checkpoint_every=1)
S=$T/work/study
ROWS=$("$HOST_BIN" compare "${STUDY_ARGS[@]}" --out "$S" --plan)
[ "$ROWS" = 4 ] || fail "--plan printed $ROWS rows, expected 4"
FIRST=$(sed -n 2p "$S/plan.tsv" | cut -f2)

cd "$T/work"
export CLIPLAB_HOST=$HOST_BIN
N=$ROWS
ARRAY=$(sbatch --parsable --array=0-$((N-1))%16 "$ROOT/contrib/slurm/cells.sbatch" "$S") ||
  fail "sbatch of the cells array: $ARRAY"
JOB=${ARRAY%%;*}
# The collect job waits for every task (a requeued one too); --wait makes
# this script wait for it in turn.
sbatch --wait --dependency=afterany:$ARRAY "$ROOT/contrib/slurm/collect.sbatch" "$S" \
  >"$T/sbatch.out" 2>&1 &
WAITER=$!
PIDS+=("$WAITER")
# TERM the first task once it has saved a checkpoint.
for _ in $(seq 1200); do
  [ -f "$S/cells/$FIRST/checkpoints/latest" ] && break
  sleep 0.05
done
[ -f "$S/cells/$FIRST/checkpoints/latest" ] || fail "row 0 never saved a checkpoint"
# scancel retries while the task requeues itself and may then report "can
# not be altered now"; the attempt records below say whether TERM arrived.
timeout 10 scancel --batch --signal=TERM "${JOB}_0" 2>"$T/scancel.err" || true
echo "sent TERM to ${JOB}_0"
# A requeued task waits about 2 minutes (Slurm's requeue delay); start it now.
for _ in $(seq 600); do
  if squeue -h -j "${JOB}_0" -o %r 2>/dev/null | grep -q BeginTime; then
    scontrol update JobId="${JOB}_0" StartTime=now && break
  fi
  sleep 0.1
done
wait "$WAITER" || fail "the collect job (sbatch --wait --dependency=afterany): $(cat "$T/sbatch.out")"
[ -f "$S/report.json" ] || fail "the collect job left no report.json"

# Row 0: interrupted, then resumed from its checkpoint and finished.
python3 - "$S" "$FIRST" <<'PY' || fail "the TERMed task did not resume its checkpoint"
import glob, json, sys
study, cell = sys.argv[1], sys.argv[2]
recs = sorted((json.load(open(p)) for p in glob.glob(f"{study}/attempts/{cell}/*.json")),
              key=lambda r: r["started_unix"])
print([(r["outcome"], r["resumed_from"], r["scheduler_task"]) for r in recs])
assert [r["outcome"] for r in recs] == ["interrupted", "finished"], recs
assert "checkpoints/update-" in (recs[1]["resumed_from"] or ""), recs[1]
doc = json.load(open(f"{study}/study.json"))
assert all(c["status"] == "finished" for c in doc["cells"]), [c["status"] for c in doc["cells"]]
PY

P=$T/work/plain
"$HOST_BIN" compare "${STUDY_ARGS[@]}" --out "$P" --jobs 2 >/dev/null 2>"$T/plain.log" || fail "the plain study failed"
python3 - "$S" "$P" <<'PY' || fail "the Slurm study's report differs from the plain study's"
import json, sys
a, b = (json.load(open(f"{d}/report.json"))["pistons"] for d in sys.argv[1:3])
assert a and a == b
PY
echo "ci-test.sh: Slurm array, TERM + requeue + resume, and the report: OK"
