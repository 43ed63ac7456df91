#!/usr/bin/env bash
# Pose2Sim's own person association + triangulation against
# `sweeppose pose2sim` on the same synthetic trials (`sweeppose bench
# --scale-write` scenes): wall time and accuracy against the truth, one
# Markdown table. See README.md.
#
#   scripts/pose2sim_compare/run.sh [CELL...]     CELL = cameras,people
#
# Environment: SWEEPPOSE (binary, default target/release/sweeppose), FRAMES
# (default 100), P2S_TIMEOUT (seconds a Pose2Sim run may take, default 600;
# on a 16-camera rig its triangulation can take minutes a frame), VENV (default /tmp/p2s/venv, made with pip install
# pose2sim==$POSE2SIM_VERSION if absent), WORK (default /tmp/p2s/work; its
# scenes/ and trials/ are remade each run).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
cd "$ROOT"

POSE2SIM_VERSION=0.10.49
SWEEPPOSE=${SWEEPPOSE:-target/release/sweeppose}
FRAMES=${FRAMES:-100}
P2S_TIMEOUT=${P2S_TIMEOUT:-600}
VENV=${VENV:-/tmp/p2s/venv}
WORK=${WORK:-/tmp/p2s/work}
if [ "$#" -gt 0 ]; then CELLS=("$@"); else CELLS=(4,2 4,4 8,2 8,4 16,2 16,4); fi
case "$SWEEPPOSE" in /*) ;; *) SWEEPPOSE="$ROOT/$SWEEPPOSE" ;; esac
[ -x "$SWEEPPOSE" ] || { echo "no sweeppose binary at $SWEEPPOSE (set SWEEPPOSE)" >&2; exit 1; }

# --- Pose2Sim in its own venv ------------------------------------------------
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
if ! "$VENV/bin/python" -c "import importlib.metadata as m, sys; sys.exit(m.version('pose2sim') != '$POSE2SIM_VERSION')" 2>/dev/null; then
    "$VENV/bin/pip" install --quiet "pose2sim==$POSE2SIM_VERSION"
fi
PY="$VENV/bin/python"
COMPARE="$PY $HERE/compare.py"
TEMPLATE=$("$PY" -c "import Pose2Sim, pathlib; print(pathlib.Path(Pose2Sim.__file__).parent / 'Demo_MultiPerson' / 'Config.toml')" 2>/dev/null)
[ -f "$TEMPLATE" ] || { echo "Pose2Sim's Demo_MultiPerson/Config.toml not found" >&2; exit 1; }

# Pose2Sim's two steps, timed without the imports (written to argv[1]).
read -r -d '' P2S_RUN <<'EOF' || true
import json, logging, sys, time
t0 = time.perf_counter()
from Pose2Sim import Pose2Sim as P2S
import Pose2Sim.personAssociation, Pose2Sim.triangulation  # the steps' own imports, not timed
logging.getLogger().setLevel(logging.INFO)  # Pose2Sim's recaps into the log
t1 = time.perf_counter()
P2S.personAssociation()
t2 = time.perf_counter()
P2S.triangulation()
t3 = time.perf_counter()
json.dump({"imports_s": t1 - t0, "association_s": t2 - t1, "triangulation_s": t3 - t2, "calls_s": t3 - t1}, open(sys.argv[1], "w"))
EOF

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", b - a }'; }

run_pose2sim() { # cell_dir
    local d=$1 rc=0 t0 t1
    t0=$(now)
    (cd "$d/pose2sim/trial" && timeout "$P2S_TIMEOUT" "$PY" -c "$P2S_RUN" "$d/pose2sim/calls.json") >"$d/pose2sim/log.txt" 2>&1 || rc=$?
    t1=$(now)
    $COMPARE record "$d/pose2sim/time.json" "$rc" "$(elapsed "$t0" "$t1")" "$d/pose2sim/log.txt" "$d/pose2sim/calls.json"
    echo "  pose2sim:  rc $rc, $(elapsed "$t0" "$t1") s" >&2
}

run_sweeppose() { # cell_dir
    local d=$1 rc=0 t0 t1
    t0=$(now)
    "$SWEEPPOSE" --quiet pose2sim "$d/sweeppose/trial" >"$d/sweeppose/log.txt" 2>&1 || rc=$?
    t1=$(now)
    $COMPARE record "$d/sweeppose/time.json" "$rc" "$(elapsed "$t0" "$t1")" "$d/sweeppose/log.txt"
    echo "  sweeppose: rc $rc, $(elapsed "$t0" "$t1") s" >&2
}

# --- scenes --------------------------------------------------------------------
mkdir -p "$WORK"
rm -rf "$WORK/scenes" "$WORK/trials"
"$SWEEPPOSE" --quiet bench --scale --scale-cells "$(IFS=';'; echo "${CELLS[*]}")" \
    --scale-frames "$FRAMES" --scale-write "$WORK/scenes"
for cell in "${CELLS[@]}"; do
    s="$WORK/scenes/${cell%,*}-cameras-${cell#*,}-people"
    for f in calibration.toml detections.jsonl truth.jsonl; do
        [ -f "$s/$f" ] || { echo "$s/$f missing: this sweeppose does not write it (--scale-write)" >&2; exit 1; }
    done
done

# --- trials and runs, the tools' order alternating from cell to cell -----------
i=0
for cell in "${CELLS[@]}"; do
    name="${cell%,*}-cameras-${cell#*,}-people"
    d="$WORK/trials/$name"
    echo "$name ($FRAMES frames)" >&2
    $COMPARE trial "$WORK/scenes/$name" "$d/pose2sim/trial" --template "$TEMPLATE" >&2
    cp -r "$d/pose2sim" "$d/sweeppose"
    if [ $((i % 2)) -eq 0 ]; then
        run_pose2sim "$d"; run_sweeppose "$d"
    else
        run_sweeppose "$d"; run_pose2sim "$d"
    fi
    i=$((i + 1))
done

# --- the by-hand check of axes and frame numbers, then the table ----------------
first="$WORK/trials/${CELLS[0]%,*}-cameras-${CELLS[0]#*,}-people"
for cell in "${CELLS[@]}"; do # the first cell where both wrote files
    d="$WORK/trials/${cell%,*}-cameras-${cell#*,}-people"
    if ls "$d"/pose2sim/trial/pose-3d/*.trc >/dev/null 2>&1 && ls "$d"/sweeppose/trial/pose-3d/*.trc >/dev/null 2>&1; then
        first=$d; break
    fi
done
scene="$WORK/scenes/$(basename "$first")"
{
    echo "# check on $(basename "$first")"
    $COMPARE check "$scene" "$first/pose2sim/trial/pose-3d" Pose2Sim || true
    $COMPARE check "$scene" "$first/sweeppose/trial/pose-3d" sweeppose || true
} | tee "$WORK/check.txt" >&2

echo
$COMPARE table "$WORK" "${CELLS[@]}" | tee "$WORK/table.md"
echo
echo "Pose2Sim timeout ${P2S_TIMEOUT} s a run. Pose2Sim $("$PY" -c "import importlib.metadata as m; print(m.version('pose2sim'))"); CPU: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; $FRAMES frames"
