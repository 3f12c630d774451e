#!/usr/bin/env bash
# Issue 15 against a real SLURM: brings up munged, slurmctld and slurmd on this machine
# (tests/cluster/slurm_env.sh), runs a 24-frame synthetic `tuv run` as a 4-task array through
# `tuv cluster submit`, and checks that every output equals a one-process `tuv run` of the same
# config; then cancels one task of a second, slowed-down run mid-way, submits again, and checks
# the same, with no temporary file left. Prints the timings. Needs root (it starts the daemons);
# installs slurm-wlm and munge from Debian when missing. Run by .ci/run after the test suite.
set -euo pipefail
cd "$(dirname "$0")/../.."
tuv=$PWD/build/tuv
if [ "$(id -u)" -ne 0 ]; then
  echo "cluster test: skipped: it starts slurmctld and slurmd, which needs root" >&2
  exit 0
fi
[ -x "$tuv" ] || { echo "cluster test: build/tuv missing: run ./setup.sh first" >&2; exit 1; }
source tests/cluster/slurm_env.sh
slurm_install
work=$(mktemp -d /tmp/tuv-cluster.XXXXXX)
passed=""
# The folder is kept when the test fails, for a look at what differs.
trap 'slurm_stop; if [ -n "$passed" ]; then rm -rf "$work"; else echo "cluster test: failed: see $work" >&2; fi' EXIT
slurm_start "$work/slurm"
export TUV_CACHE_DIR=$work/cache  # the one-process runs; the jobs use their node-local cache

cat > "$work/run.json" <<JSON
{"input": {"synth": true}, "synth": {"frames": 24, "width": 96, "height": 96}, "tile": 32,
 "optimize": {"steps": 40}}
JSON

# Every output of run $2 equals run $1's, byte for byte, but for what records time: the stage
# and run records (times, absolute paths), the report, the jobs' own folder, and in JSON and CSV
# files the timing fields ("seconds", "*_s" columns), compared without them.
compare() {
  /usr/bin/python3 - "$1" "$2" <<'PY'
import csv, io, json, os, sys
ref, run = sys.argv[1:]
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k != "seconds"}
    return [strip(x) for x in v] if isinstance(v, list) else v
def rows(path):
    table = list(csv.reader(io.StringIO(open(path).read())))
    keep = [i for i, h in enumerate(table[0]) if h != "seconds" and not h.endswith("_s")] if table else []
    return [[r[i] for i in keep if i < len(r)] for r in table]
def finished(path):
    records = [json.loads(line) for line in open(path) if line.strip()]
    return {r["frame"]: [f[0] for f in r["files"]] for r in records}  # names: sizes and CRCs follow timings
bad = 0
for root, _, files in os.walk(ref):
    for name in files:
        rel = os.path.relpath(os.path.join(root, name), ref)
        if name == "stage.json" or name.endswith(".lock") or rel == "run.json" or rel.split(os.sep)[0] in ("report", "slurm"):
            continue
        a, b = os.path.join(ref, rel), os.path.join(run, rel)
        if not os.path.exists(b):
            same = False
        elif name == ".tuv-finished.jsonl":  # in the order frames finished; the files themselves are compared apart
            same = finished(a) == finished(b)
        elif name.endswith(".json"):
            same = strip(json.load(open(a))) == strip(json.load(open(b)))
        elif name.endswith(".csv"):
            same = rows(a) == rows(b)
        else:
            same = open(a, "rb").read() == open(b, "rb").read()
        if not same:
            print(f"cluster test: {rel} differs", file=sys.stderr)
            bad = 1
if not os.path.exists(os.path.join(ref, "eval", "eval.md")):
    print("cluster test: no eval in the one-process run", file=sys.stderr)
    bad = 1
sys.exit(bad)
PY
}
now() { echo $(($(date +%s%N) / 1000000)); }  # ms
seconds() { awk -v ms="$1" 'BEGIN { printf "%.1f", ms / 1000 }'; }
jobs_of() { sed -n 's/^cluster: array job \([0-9]*\) .* then job \([0-9]*\) .*/\1,\2/p' "$1"; }

start=$(now)
"$tuv" run --config "$work/run.json" --out "$work/ref" > "$work/ref.log" 2>&1
one=$(seconds $(($(now) - start)))

# 1. A 4-task array, then the finishing job.
start=$(now)
"$tuv" cluster submit --config "$work/run.json" --out "$work/run" --tasks 4 --cpus-per-task 1 | tee "$work/submit.log"
ids=$(jobs_of "$work/submit.log")
slurm_wait "$ids"
array=$(seconds $(($(now) - start)))
"$tuv" cluster status "$work/run"
compare "$work/ref" "$work/run"
grep -q "shard 2/4 from SLURM_ARRAY_TASK_ID" "$work/run/slurm/logs/shard-2.log"
echo "cluster test: 4-task array: every output equals the one-process run"

# 2. One task cancelled while it runs (frames slowed down), then the same submit again.
export TUV_TEST_FRAME_DELAY_MS=400  # sbatch passes the environment on
"$tuv" cluster submit --config "$work/run.json" --out "$work/fault" --tasks 4 --cpus-per-task 1 > "$work/submit2.log"
ids=$(jobs_of "$work/submit2.log")
array_id=${ids%%,*}
until [ "$(squeue -h -j "${array_id}_1" -o %T 2>/dev/null)" = RUNNING ]; do sleep 0.5; done
# Shard 1 of 4 has frames 6-11: cancel it once it has finished one of them.
for _ in $(seq 1 240); do [ -f "$work/fault/extend/frame6.npy" ] && break; sleep 0.25; done
[ -f "$work/fault/extend/frame6.npy" ] || { echo "cluster test: shard 1 finished no frame" >&2; exit 1; }
scancel "${array_id}_1"
kept=$(stat -c %Y.%i "$work/fault/extend/frame6.npy")
while [ -n "$(squeue -h -j "$array_id" 2>/dev/null)" ]; do sleep 1; done
scancel "${ids##*,}" 2>/dev/null || true  # its dependency can no longer be met
"$tuv" cluster status "$work/fault" | tee "$work/status2.log"
grep -q "shards not finished: 1" "$work/status2.log"
unset TUV_TEST_FRAME_DELAY_MS
"$tuv" cluster submit --config "$work/run.json" --out "$work/fault" --tasks 4 --cpus-per-task 1 > "$work/submit3.log"
slurm_wait "$(jobs_of "$work/submit3.log")"
compare "$work/ref" "$work/fault"
[ "$(stat -c %Y.%i "$work/fault/extend/frame6.npy")" = "$kept" ] ||
  { echo "cluster test: a frame finished before the cancel was made again" >&2; exit 1; }
left=$(find "$work/fault" -name '.tuv-tmp-*' | wc -l)
[ "$left" -eq 0 ] || { echo "cluster test: $left temporary file(s) left" >&2; exit 1; }
echo "cluster test: a cancelled task, submitted again: its finished frames kept, every output equals the one-process run, no temporary left"

# 3. SLURM's own overhead: a 4-task array of no-op tasks, from submission to the last one's end.
start=$(now)
noop=$(sbatch --parsable --array=0-3 --cpus-per-task=1 -o /dev/null --wrap true)
slurm_wait "$noop"
overhead=$(seconds $(($(now) - start)))
printf 'cluster test: timings (%s, %s CPUs): one process %s s; 4-task array + finishing job %s s; a no-op 4-task array %s s\n' \
  "$(hostname -s)" "$(nproc)" "$one" "$array" "$overhead"
passed=yes
