#!/usr/bin/env bash
# 'make run': the main job. Launches the Triangle Top scenario on the real ROS graph with
# the stub standing in for the hardware, records a bag, stops once the formation has held
# for 3 s (or after the scenario's 120 s), then analyses the bag.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
SCENARIO=${SCENARIO:-triangle_top}
RATE=${RATE:-3}
mkdir -p bags results
# The command links are signed (docs/protocol.md, 'Signed frames'): a key of this
# simulation's own, made once in the ignored folder .keys/ (mode 0600).
KEY="$ROOT/.keys/sim.key"
if [ ! -f "$KEY" ]; then
  mkdir -p "$ROOT/.keys" && chmod 700 "$ROOT/.keys"
  python -m airground_formation keygen --out "$KEY" | sed 's/^/[run] /'
fi
count_bags() { find bags -maxdepth 1 -name "${SCENARIO}_*.bag" | wc -l; }
before=$(count_bags)
echo "[run] launching $SCENARIO in simulation (rate x$RATE, /use_sim_time), recording into bags/"
roslaunch airground_formation sim.launch scenario:="$SCENARIO" rate:="$RATE" record:=true \
  bag_dir:="$ROOT/bags" key_file:="$KEY" hold_time:=3 duration:=120 update_frequency:=50 \
  > results/run_roslaunch.log 2>&1 || true
grep -E "formation_monitor:|stub: stopped|stub: command links" results/run_roslaunch.log | sed 's/^/[run] /' || true
bag=$(find bags -maxdepth 1 -name "${SCENARIO}_*.bag" -printf '%T@ %p\n' | sort -n | tail -n 1 | cut -d' ' -f2)
if [ -z "$bag" ] || [ "$(count_bags)" -le "$before" ]; then
  echo "[run] no new bag was recorded; see results/run_roslaunch.log" >&2
  exit 1
fi
plot="results/$(basename "${bag%.bag}").png"
echo "[run] analysing $bag"
python -m airground_formation analyze "$bag" --scenario "$SCENARIO" --plot "$plot"
python -m airground_formation simulate --scenario "$SCENARIO" | sed -n '2,4p' | sed 's/^/[run] offline study:/'
echo "[run] bag: $ROOT/$bag"
echo "[run] plot: $ROOT/$plot"
echo "[run] launch log: $ROOT/results/run_roslaunch.log"
