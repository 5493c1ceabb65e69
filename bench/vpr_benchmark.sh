#!/usr/bin/env bash
# The VPR benchmark protocol at its real size: `submerge vpr-eval` with positions against
# VPR-methods-evaluation's evaluation step (bench/vpr_benchmark_faiss.py: np.load, faiss
# IndexFlatL2 add + search, scikit-learn radius_neighbors, R@N), whole processes including
# the reading of the files, alternating, on the same files, with the same threads. Prints a
# Markdown table: wall and user+sys seconds, peak resident memory, R@1/5/10/20 of each run,
# then submerge's peak memory on 1 thread.
#
#   bench/vpr_benchmark.sh [--db 1000000] [--queries 2000] [--dim 512] [--rounds 3]
#                          [--threads 2] [--dir DIR] [--submerge target/release/submerge]
#                          [--no-faiss]
#
# Needs python3 with numpy, faiss-cpu and scikit-learn, and /usr/bin/time. The inputs are
# generated once into DIR (default /tmp/submerge-vpr-DBxQ) by bench/vpr_benchmark_data.py.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
db=1000000 queries=2000 dim=512 rounds=3 threads=2 dir="" bin="$here/../target/release/submerge" faiss=1
while [ $# -gt 0 ]; do
  case "$1" in
    --db) db=$2; shift 2 ;;
    --queries) queries=$2; shift 2 ;;
    --dim) dim=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --dir) dir=$2; shift 2 ;;
    --submerge) bin=$2; shift 2 ;;
    --no-faiss) faiss=0; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
dir=${dir:-/tmp/submerge-vpr-${db}x${queries}x${dim}}
[ -x "$bin" ] || { echo "no submerge binary at $bin: cargo build --release" >&2; exit 2; }
if [ ! -f "$dir/db.npy" ]; then
  python3 "$here/vpr_benchmark_data.py" --db "$db" --queries "$queries" --dim "$dim" --out "$dir"
fi
export RAYON_NUM_THREADS=$threads OMP_NUM_THREADS=$threads
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | xargs)
echo "CPU: $cpu, $(nproc) cores; $threads threads; $db x $dim database, $queries queries"
echo
echo "| run | tool | wall s | user+sys s | peak MB | R@1 | R@5 | R@10 | R@20 |"
echo "|---:|---|---:|---:|---:|---:|---:|---:|---:|"
measure() { # round, tool name, json file, command...
  local round=$1 name=$2 json=$3; shift 3
  /usr/bin/time -f "%e %U %S %M" -o "$dir/time" "$@" > /dev/null 2> "$dir/stderr" \
    || { cat "$dir/stderr" >&2; exit 1; }
  read -r wall user sys peak < "$dir/time"
  python3 - "$json" "$round" "$name" "$wall" "$user" "$sys" "$peak" <<'PY'
import json, sys
path, run, name, wall, user, sys_, peak = sys.argv[1:]
r = json.load(open(path))["recall_at_n"]
recall = " | ".join(f"{100 * r[k]:.1f}" for k in ("1", "5", "10", "20"))
print(f"| {run} | {name} | {float(wall):.2f} | {float(user) + float(sys_):.2f} | {int(peak) // 1024} | {recall} |")
PY
}
sub=(vpr-eval --quiet --database "m=$dir/db.npy" --queries "$dir/queries.npy"
     --db-positions "$dir/db_positions.npy" --query-positions "$dir/query_positions.npy"
     --json "$dir/submerge.json")
for r in $(seq 1 "$rounds"); do
  measure "$r" submerge "$dir/submerge.json" "$bin" "${sub[@]}"
  if [ "$faiss" = 1 ]; then
    measure "$r" "faiss + scikit-learn" "$dir/faiss.json" python3 "$here/vpr_benchmark_faiss.py" --no-lists \
      --database "$dir/db.npy" --queries "$dir/queries.npy" \
      --db-positions "$dir/db_positions.npy" --query-positions "$dir/query_positions.npy" --json "$dir/faiss.json"
  fi
done
export RAYON_NUM_THREADS=1
measure 1 "submerge, 1 thread" "$dir/submerge.json" "$bin" "${sub[@]}"
