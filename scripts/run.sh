#!/usr/bin/env bash
# 'make run': the main job. Until the ROS scenario lands, it prints the gain
# synthesis report for both configs, runs the offline study of Triangle Top, and
# writes pole plots, gain files, a figure and a bag into results/.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
mkdir -p results
for cfg in simulation experiment; do
  python -m airground_formation gains --config "config/gains_$cfg.yaml" --published \
    --plot "results/poles_${cfg}_published.png"
  echo
  python -m airground_formation gains --config "config/gains_$cfg.yaml" \
    --plot "results/poles_${cfg}_synthesised.png" --out "results/gains_${cfg}_synthesised.yaml"
  echo
done
python -m airground_formation simulate --scenario triangle_top \
  --plot results/triangle_top_ideal.png --bag results/triangle_top_ideal.bag
echo
echo "Pole plots, synthesised gain files, the Triangle Top figure and bag are in $ROOT/results/"
