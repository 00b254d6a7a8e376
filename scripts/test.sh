#!/usr/bin/env bash
# 'make test': the whole suite. pytest's exit status is kept as it is, so a run
# that collects no test (status 5) fails.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
python -m pytest -c "$ROOT/pytest.ini" "$ROOT/test"
