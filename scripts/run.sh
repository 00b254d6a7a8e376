#!/usr/bin/env bash
# 'make run': the main job. Until the ROS scenario lands, it prints the gain
# synthesis report for both configs and writes the pole plots into results/.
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
echo "Pole plots and synthesised gain files are in $ROOT/results/"
