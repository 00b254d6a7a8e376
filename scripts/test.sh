#!/usr/bin/env bash
# 'make test': the whole suite. pytest's exit status is kept as it is, so a run that
# collects no test (status 5) fails.
#   - The main suite (Python 3.11 on Debian 12) on pytest-xdist workers: the tests of
#     test/integration (the ROS graphs) in AIRGROUND_GRAPH_LANES lanes (default 2), each
#     lane on a worker of its own, its graphs one after another (test/conftest.py balances
#     the lanes on test/integration/durations.json); the unit tests on one more worker and
#     on every lane's worker once its graphs are done.
#   - Meanwhile the Python 3.8 pass (scripts/py38.sh: Noetic's interpreter and pins), whose
#     output is printed when it ends; it says so when it is skipped.
# The graphs are paced (the stub's clock waits for the station), so the load of a lane
# beside them costs wall time, not correctness.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
# shellcheck disable=SC1091
source scripts/env.sh
lanes=${AIRGROUND_GRAPH_LANES:-2}
case "$lanes" in
  ''|*[!0-9]*|0) echo "make test: AIRGROUND_GRAPH_LANES=$lanes: must be an integer >= 1" >&2; exit 2 ;;
esac
export AIRGROUND_GRAPH_LANES=$lanes
# The Python 3.8 venvs first: test/integration/test_graph_py38.py runs the live graph's
# nodes under CPython 3.8 from .venv38-node (it skips, saying so, when there is none).
py38=0
bash scripts/py38.sh --setup-only || py38=$?
if [ "$py38" -eq 0 ] && [ -x "$ROOT/.venv38-node/bin/python" ]; then
  export AIRGROUND_VENV38_NODE="$ROOT/.venv38-node"
fi
log38=$(mktemp "${TMPDIR:-/tmp}/airground-py38.XXXXXX")
trap 'rm -f "$log38"' EXIT
pid38=""
if [ "$py38" -eq 0 ]; then
  bash scripts/py38.sh > "$log38" 2>&1 &
  pid38=$!
fi
start=$SECONDS
status=0
python -m pytest -c "$ROOT/pytest.ini" -n $((lanes + 1)) --dist loadgroup "$ROOT/test" || status=$?
if [ -n "$pid38" ]; then
  wait "$pid38" || py38=$?
  echo "---- Python 3.8 pass (scripts/py38.sh), run beside the main suite ----"
  cat "$log38"
fi
echo "make test: main suite (Python $(python -c 'import platform; print(platform.python_version())')) exit $status; Python 3.8 pass exit $py38; $((SECONDS - start)) s"
[ "$status" -ne 0 ] && exit "$status"
exit "$py38"
