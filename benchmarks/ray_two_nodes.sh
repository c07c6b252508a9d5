#!/usr/bin/env bash
# A Ray cluster of two nodes on one machine (issue 27, Deliver item 4): does
# `toe-walker compare --ray auto` give the local executor's report, and does a rerun after
# a worker node is lost mid-run finish with the same figures?
#
#   1. `ray start --head --num-cpus 1` and `ray start --address HEAD --num-cpus 1`, each with
#      its own temp folder (two raylets, one CPU each); RAY_ADDRESS points `--ray auto` at
#      this cluster and nothing else on the machine.
#   2. compare --budget tiny --seeds 2 with the local executor (--workers 2) and with
#      --ray auto, each in its own runs root; their reports are diffed (REPORT_FILES).
#   3. compare --ray auto again into a third runs root; once a training run has begun, the
#      worker node is stopped (its raylet and the processes of that node, found by a marker
#      in their environment and killed by pid: `ray stop` would stop every node of the
#      machine);
#      then the same command is rerun on the head node alone and its report diffed with
#      the local one; the files under the training runs that the rerun wrote are listed.
#
# Usage: benchmarks/ray_two_nodes.sh [OUT_DIR]     (default: a new folder under /tmp)
# Environment: ENV_ID (default ToeWalkerPlanar-v1), PORT (default 6391), PYTHON.
# Runs this checkout's code (PYTHONPATH), niced. Output: OUT_DIR/log.txt and the runs roots.
# Figures of a run: docs/ray.md, "Two nodes on one machine".
set -u -o pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${1:-$(mktemp -d /tmp/ray-two-nodes.XXXXXX)}
ENV_ID=${ENV_ID:-ToeWalkerPlanar-v1}
PORT=${PORT:-6391}
PYTHON=${PYTHON:-python}
REPORT_FILES=(aggregate.json episodes.csv summary.csv example_trajectories.json)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
LOG="$OUT/log.txt"
HEAD_TMP="$OUT/ray-head"
WORKER_TMP="$OUT/ray-worker"
mkdir -p "$HEAD_TMP" "$WORKER_TMP"
export PYTHONPATH="$REPO${PYTHONPATH:+:$PYTHONPATH}"
export RAY_ADDRESS="127.0.0.1:$PORT"
export RAY_USAGE_STATS_ENABLED=0
RAY=(nice -n 10 "$PYTHON" -m ray.scripts.scripts)
COMPARE=(nice -n 10 "$PYTHON" -m toe_env.cli compare --env "$ENV_ID" --budget tiny --seeds 2
         --no-progress)

say() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$LOG"; }

# The pids of the processes one node runs: each node is started with TOE_RAY_NODE=<its temp
# folder> in its environment, which its raylet, agents and workers inherit (their command
# lines do not tell: Ray renames its agents "ray::DashboardAgent", "ray::RuntimeEnvAgent",
# and these outlive the raylet, reparented to init, unless they are stopped too).
node_pids() {
    local dir=$1 pid
    for pid in /proc/[0-9]*; do
        pid=${pid#/proc/}
        [ "$pid" = "$$" ] && continue
        if tr '\0' '\n' < "/proc/$pid/environ" 2>/dev/null | grep -qxF -- "TOE_RAY_NODE=$dir"; then
            echo "$pid"
        fi
    done
}

stop_node() {  # stop_node TEMP_DIR: SIGTERM, then SIGKILL after 10 s, by pid
    local pids
    pids=$(node_pids "$1")
    [ -z "$pids" ] && return 0
    say "stopping the node of $1: pids $(echo $pids | tr '\n' ' ')"
    kill -TERM $pids 2>/dev/null
    for _ in $(seq 10); do
        sleep 1
        pids=$(node_pids "$1")
        [ -z "$pids" ] && return 0
    done
    kill -KILL $pids 2>/dev/null
}

cleanup() {
    stop_node "$WORKER_TMP"
    stop_node "$HEAD_TMP"
}
trap cleanup EXIT

report_diff() {  # report_diff A B: 0 if the report files are equal
    local a=$1 b=$2 f rc=0
    for f in "${REPORT_FILES[@]}"; do
        if cmp -s "$a/$f" "$b/$f"; then
            say "  $f: identical"
        else
            say "  $f: DIFFERS"
            diff <(head -c 2000 "$a/$f") <(head -c 2000 "$b/$f") >> "$LOG" 2>&1
            rc=1
        fi
    done
    return $rc
}

say "repository $REPO, output $OUT, env $ENV_ID, head at $RAY_ADDRESS"
TOE_RAY_NODE="$HEAD_TMP" "${RAY[@]}" start --head --port "$PORT" --num-cpus 1 --temp-dir "$HEAD_TMP" \
    --include-dashboard false --disable-usage-stats >> "$LOG" 2>&1 \
    || { say "ray start --head failed"; exit 1; }
TOE_RAY_NODE="$WORKER_TMP" "${RAY[@]}" start --address "$RAY_ADDRESS" --num-cpus 1 --temp-dir "$WORKER_TMP" \
    --disable-usage-stats >> "$LOG" 2>&1 \
    || { say "ray start --address failed"; exit 1; }
"$PYTHON" - >> "$LOG" 2>&1 <<'EOF'
import ray
ray.init(address="auto", log_to_driver=False)
nodes = [n for n in ray.nodes() if n["Alive"]]
print(f"cluster: {len(nodes)} nodes alive, {ray.cluster_resources().get('CPU')} CPUs")
EOF
tail -1 "$LOG"

say "1/4 local executor (--workers 2)"
start=$SECONDS
"${COMPARE[@]}" --workers 2 --runs-root "$OUT/local" --out "$OUT/local/report" >> "$LOG" 2>&1
say "local: rc $?, $((SECONDS - start)) s"

say "2/4 --ray auto on the two nodes"
start=$SECONDS
"${COMPARE[@]}" --ray auto --runs-root "$OUT/ray" --out "$OUT/ray/report" >> "$LOG" 2>&1
say "ray: rc $?, $((SECONDS - start)) s"
report_diff "$OUT/local/report" "$OUT/ray/report" && say "ray report == local report"

say "3/4 --ray auto again; the worker node stopped once a training run has begun"
start=$SECONDS
"${COMPARE[@]}" --ray auto --runs-root "$OUT/lost" --out "$OUT/lost/report" \
    > "$OUT/lost.log" 2>&1 &
compare_pid=$!
for _ in $(seq 600); do
    if ls -d "$OUT"/lost/compare/*/*_seed* > /dev/null 2>&1; then break; fi
    kill -0 "$compare_pid" 2>/dev/null || break
    sleep 0.5
done
say "runs begun: $(ls -d "$OUT"/lost/compare/*/*_seed* 2>/dev/null | xargs -r -n1 basename | tr '\n' ' ')"
stop_node "$WORKER_TMP"
wait "$compare_pid"
rc=$?
cat "$OUT/lost.log" >> "$LOG"
say "run with the lost node: rc $rc, $((SECONDS - start)) s"

say "4/4 the same command rerun (head node only)"
touch "$OUT/before-rerun"
start=$SECONDS
"${COMPARE[@]}" --ray auto --runs-root "$OUT/lost" --out "$OUT/lost/report" \
    > "$OUT/rerun.log" 2>&1
rc=$?
cat "$OUT/rerun.log" >> "$LOG"
say "rerun: rc $rc, $((SECONDS - start)) s; what it said of the runs:"
grep -iE "reus|resum|retrain|train" "$OUT/rerun.log" | head -20 | tee -a "$LOG"
say "files of the training runs the rerun wrote (none: it reused them all):"
find "$OUT"/lost/compare -path '*_seed*' -type f -newer "$OUT/before-rerun" | sort \
    | sed "s|$OUT/||" | tee -a "$LOG"
report_diff "$OUT/local/report" "$OUT/lost/report" && say "rerun report == local report"
say "done; log in $LOG"
