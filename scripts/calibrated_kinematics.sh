#!/usr/bin/env bash
# Issue 30's kinematics check (docs/calibration.md, "Pose2Sim's kinematics on the rig
# found"): the Pose2Sim demo trial S00_P01_T02 through `sweeppose pose2sim` twice, on
# copies of the session: (a) with the demo's own Qualisys calibration, (b) after
# `sweeppose pose2sim --calibrate` wrote Calib_keypoints.toml from the trial's own 2D
# poses (the newest calibration, which the next run takes). Then Pose2Sim's filtering and
# kinematics (OpenSim scaling and inverse kinematics) on each, and the marker RMS per
# person as OpenSim reports it.
#
#   PYTHON=/path/to/venv/bin/python scripts/calibrated_kinematics.sh
#
# PYTHON must have `pip install pose2sim` (0.10.49 brings OpenSim 4.6; about 5 minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
"$python" -c "import Pose2Sim" 2>/dev/null || {
  echo "$python has no Pose2Sim: pip install pose2sim (and give PYTHON=...)" >&2
  exit 1
}
demo=../shared/data/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session
[ -d "$demo" ] || { echo "no $demo" >&2; exit 1; }
trial=S00_P01_MultiParticipants/S00_P01_T02_Participants1-2
cargo build --release --quiet
bin=$PWD/target/release/sweeppose
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for v in a b; do
  mkdir -p "$tmp/$v"
  cp -r "$demo" "$tmp/$v/S00_Demo_Session"
  # Pose2Sim's own triangulation is not to be read by mistake.
  find "$tmp/$v" -type d \( -name pose-3d -o -name pose-associated \) -prune -exec rm -rf {} +
done
"$bin" --quiet pose2sim "$tmp/a/S00_Demo_Session/$trial"
"$bin" --quiet pose2sim "$tmp/b/S00_Demo_Session/$trial" --calibrate
"$bin" --quiet pose2sim "$tmp/b/S00_Demo_Session/$trial"
for v in a b; do
  case $v in a) echo "== the demo's calibration (Calib_qualisys.toml)" ;; b) echo "== the rig sweeppose calibrated from the trial (Calib_keypoints.toml)" ;; esac
  (cd "$tmp/$v" && "$python" "$OLDPWD/examples/python/pose2sim_kinematics.py" "S00_Demo_Session/$trial" 2>&1 | grep "marker RMS")
done
