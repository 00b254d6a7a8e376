#!/usr/bin/env bash
# 'make test': the whole suite. pytest's exit status is kept as it is, so a run
# that collects no test (status 5) fails. Then the Python 3.8 pass (scripts/py38.sh:
# Noetic's interpreter and pins), which says so when it is skipped.
# Two pytest-xdist workers: every test of test/integration (the ROS graphs) runs on one of
# them, one after another (test/conftest.py groups them), while the unit tests share the
# other; the two Python 3.8 passes are unit tests only, on two workers as well.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
# The Python 3.8 venvs first: test/integration/test_graph_py38.py runs the live graph's
# nodes under CPython 3.8 from .venv38-node (it skips, saying so, when there is none).
py38=0
bash scripts/py38.sh --setup-only || py38=$?
if [ "$py38" -eq 0 ] && [ -x "$ROOT/.venv38-node/bin/python" ]; then
  export AIRGROUND_VENV38_NODE="$ROOT/.venv38-node"
fi
status=0
python -m pytest -c "$ROOT/pytest.ini" -n 2 --dist loadgroup "$ROOT/test" || status=$?
[ "$py38" -ne 0 ] || bash scripts/py38.sh || py38=$?
echo "make test: main suite (Python $(python -c 'import platform; print(platform.python_version())')) exit $status; Python 3.8 pass exit $py38"
[ "$status" -ne 0 ] && exit "$status"
exit "$py38"
