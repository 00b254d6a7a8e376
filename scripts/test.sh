#!/usr/bin/env bash
# 'make test': the whole suite. pytest's exit status is kept as it is, so a run that
# collects no test (status 5) fails.
#   - The main suite (Python 3.11 on Debian 12) on pytest-xdist workers: the tests of
#     test/integration (the ROS graphs) in AIRGROUND_GRAPH_LANES lanes (default 2), each
#     lane on a worker of its own, its graphs one after another (test/conftest.py balances
#     the lanes on test/integration/durations.json); the unit tests on one more worker and
#     on every lane's worker once its graphs are done.
#   - Then the Python 3.8 pass (scripts/py38.sh: Noetic's interpreter and pins); it says so
#     when it is skipped. (Not beside the main suite: with two graphs and the unit workers
#     it would load a 2-core machine past what the paced graphs were measured under.)
# The graphs are paced (the stub's clock waits for the station) and have ports of their own.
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
start=$SECONDS
status=0
python -m pytest -c "$ROOT/pytest.ini" -n $((lanes + 1)) --dist loadgroup "$ROOT/test" || status=$?
main_s=$((SECONDS - start))
[ "$py38" -ne 0 ] || bash scripts/py38.sh || py38=$?
echo "make test: main suite (Python $(python -c 'import platform; print(platform.python_version())')) exit $status in $main_s s; Python 3.8 pass exit $py38; $((SECONDS - start)) s in all"
[ "$status" -ne 0 ] && exit "$status"
exit "$py38"
