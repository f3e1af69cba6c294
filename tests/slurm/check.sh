#!/usr/bin/env bash
# README's season job array on a real scheduler: a single-node Slurm cluster on this machine
# (Debian's slurm-wlm and munge; munged, slurmctld and slurmd on localhost, started and stopped
# here, state in a scratch folder), tools/slurm/season.sbatch submitted as README submits it
# with `sbatch --array=0-11` (12 shards: shard 10 and 11 sort after 2 only with the padded
# names) over a small synthetic orchard whose clouds are extracted first, then the shard files
# joined as README joins them must equal one `pomona batch` run: the same lines in the same
# order, the same matches and unmatched detections, scores within 1e-4, the golden tests'
# tolerance: a shard batches other pairs together, which changes the GEMMs' row blocks and the
# kernels OpenBLAS picks for them (scores of a 60-cluster orchard batched 16 or 256 pairs at a
# time differ by up to 3e-6 in fp32; a CI run saw 1.4e-5 between shards). Where the native
# backend has bf16 products (`pomona devices` says so), a bf16 rounding that flips on such a
# last-bit difference moves a score by up to a few 1e-3: there the bound is 1e-2.
# Usage: check.sh BUILD_DIR SOURCE_DIR. Exit 77 (skipped) without slurm or munge, unless
# POMONA_REQUIRE_PEERS is set (ctest), where that is a failure.
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
need=(munged mungekey slurmctld slurmd sbatch sinfo)
for b in "${need[@]}"; do
  if ! command -v "$b" > /dev/null && [[ ! -x /usr/sbin/$b ]]; then
    echo "check.sh: $b is missing (tools/install-deps.sh all installs slurm-wlm and munge)" >&2
    [[ -n "${POMONA_REQUIRE_PEERS:-}" && "${POMONA_REQUIRE_PEERS}" != 0 ]] && exit 1
    exit 77
  fi
done
export PATH=$build:$PATH:/usr/sbin
tmp=$(mktemp -d /tmp/pomona_slurm_XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "check.sh: $*" >&2
  for f in "$tmp"/*.log; do [[ -f $f ]] && { echo "--- $f" >&2; tail -20 "$f" >&2; }; done
  exit 1
}

# munge: its own key, socket and state in the scratch folder.
mungekey -c -k "$tmp/munge.key" > /dev/null
chmod 600 "$tmp/munge.key"
munged -F --force --key-file="$tmp/munge.key" --socket="$tmp/munge.sock" --pid-file="$tmp/munged.pid" \
  --log-file="$tmp/munged.log" --seed-file="$tmp/munged.seed" &
pids+=($!)

# Slurm: one node (this machine), ports picked free, no accounting, no cgroups.
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
host=$(hostname -s)
mkdir -p "$tmp/state" "$tmp/spool"
cat > "$tmp/slurm.conf" << CONF
ClusterName=pomona-check
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(port)
SlurmdPort=$(port)
SlurmUser=$(id -un)
AuthType=auth/munge
AuthInfo=socket=$tmp/munge.sock
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SlurmdTimeout=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
for i in $(seq 50); do [[ -S $tmp/munge.sock ]] && break; sleep 0.1; done
slurmctld -D -i -f "$SLURM_CONF" > "$tmp/slurmctld.out.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$tmp/slurmd.out.log" 2>&1 &
pids+=($!)
for i in $(seq 120); do
  state=$(sinfo -h -o %T 2> /dev/null || true)
  [[ $state == idle ]] && break
  sleep 0.5
done
[[ $state == idle ]] || fail "the Slurm node did not come up (state '${state:-none}')"

# A small orchard, its clouds extracted once (as README does before submitting the array).
ds=$tmp/season
POMONA_DEVICE=cpu-native pomona synth --out "$ds" --clusters 3 --seed "$((RANDOM % 90000 + 1000))" > /dev/null
POMONA_DEVICE=cpu-native pomona extract-dataset "$ds" > /dev/null 2>&1 || fail "extract-dataset failed"
POMONA_DEVICE=cpu-native pomona batch "$ds" --out "$tmp/whole.jsonl" 2> /dev/null || fail "the single batch run failed"
pairs=$(wc -l < "$tmp/whole.jsonl")
(( pairs >= 12 )) || fail "the orchard has $pairs pairs, fewer than 12 shards"

# README's script is the one in tools/slurm; submitted as README submits it, the array sized for
# this orchard.
/usr/bin/python3 - "$src/README.md" "$src/tools/slurm/season.sbatch" << 'PY' || fail "README's Slurm script is not tools/slurm/season.sbatch"
import sys
readme, script = open(sys.argv[1]).read(), open(sys.argv[2]).read()
assert "```bash\n" + script + "```" in readme
PY
cd "$tmp"
jid=$(sbatch --parsable --wait --array=0-11 --export=ALL,DATASET="$ds",POMONA_DEVICE=cpu-native \
  --output="$tmp/task-%a.log" "$src/tools/slurm/season.sbatch") || fail "sbatch --wait reported a failed task"
shards=$(ls "$ds"/results.*.jsonl | wc -l)
[[ $shards == 12 ]] || fail "$shards shard files, not 12"
cat "$ds"/results.*.jsonl > "$tmp/joined.jsonl"
tol=1e-4
if pomona devices 2>/dev/null | grep "bf16 products:" > /dev/null; then tol=1e-2; fi
/usr/bin/python3 - "$tmp/whole.jsonl" "$tmp/joined.jsonl" "$tol" << 'PY' || fail "the joined shards differ from one batch run"
import json, sys
whole = [json.loads(l) for l in open(sys.argv[1])]
joined = [json.loads(l) for l in open(sys.argv[2])]
assert len(whole) == len(joined), f"{len(joined)} joined lines, {len(whole)} in one run"
for n, (w, j) in enumerate(zip(whole, joined), 1):
    def shape(r):
        return {k: v for k, v in r.items() if k != "matches"}, [(m["a_mask"], m["b_mask"]) for m in r["matches"]]
    assert shape(w) == shape(j), f"line {n}: {w['a']} -> {w['b']} differs: {shape(w)} vs {shape(j)}"
    for m, k in zip(w["matches"], j["matches"]):
        assert abs(m["score"] - k["score"]) <= float(sys.argv[3]), f"line {n}: score {m['score']} vs {k['score']}"
PY
echo "check.sh: Slurm job array $jid: 12 shards, $pairs pairs, joined equal to one batch run"
