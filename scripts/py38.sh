#!/usr/bin/env bash
# The Python 3.8 pass of 'make test' (Ubuntu 20.04 / ROS Noetic's interpreter), when a
# CPython 3.8 is on the machine; otherwise it says why it is skipped and succeeds.
#   1. the ROS-free unit suite in .venv38/, with requirements/noetic.txt (the PyPI pins of
#      a Noetic set-up);
#   2. the node-side tests (the code the nodes run: station cores, control, models,
#      protocols, links, stub) in .venv38-node/, with exactly the NumPy and PyYAML of
#      Ubuntu 20.04's python3-numpy 1.17.4 and python3-yaml 5.3.1, and no numba.
# Each venv is made once and refreshed when its requirements change (safe to run again).
# With a wheelhouse (.wheelhouse/ or AIRGROUND_WHEELHOUSE, 'make wheelhouse PLATFORM=noetic')
# pip installs from it alone. 'py38.sh --setup-only' makes the venvs and runs nothing (the
# Docker image does so at build time, so that 'make test' in it needs no network).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
log() { printf '[py38] %s\n' "$*"; }

# Node-side tests: what runs inside the ROS nodes (which on Noetic run under the
# system python3 = 3.8, NumPy 1.17.4, PyYAML 5.3.1, no numba).
NODE_TESTS="test/unit/test_models.py test/unit/test_control.py test/unit/test_guard.py
  test/unit/test_controller_guard.py test/unit/test_station.py test/unit/test_start.py
  test/unit/test_protocol.py test/unit/test_jitter.py test/unit/test_stub_faults.py
  test/unit/test_jammer.py test/unit/test_teleop.py test/unit/test_subscriptions.py"
for extra in test/unit/test_natnet*.py test/unit/test_jetbot*.py test/unit/test_drone_link*.py; do
  [ -e "$extra" ] && NODE_TESTS="$NODE_TESTS $extra"
done
# (pytest, pytest-xdist and PyPI natnet are test tools: natnet decodes the NatNet frames
# independently)
NODE_PINS="numpy==1.17.4 PyYAML==5.3.1 pytest==8.3.5 pytest-xdist==3.6.1 natnet==0.3.0"
# test_guard.py's offline-study cases (Monte Carlo, CLI runs) are not node-side
NODE_DESELECT="not monte_carlo and not test_cli_ and not crossings and not guard_off_changes_nothing"

is_python38() { [ -x "$1" ] && "$1" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 8) else 1)' >/dev/null 2>&1; }

# The first CPython 3.8 that runs (a pyenv shim on PATH may exist and not run).
find_python38() {
  local candidates=() p
  [ -n "${AIRGROUND_PYTHON38:-}" ] && candidates+=("$AIRGROUND_PYTHON38")
  command -v python3.8 >/dev/null 2>&1 && candidates+=("$(command -v python3.8)")
  if command -v pyenv >/dev/null 2>&1; then
    for p in "$(pyenv root)"/versions/3.8*/bin/python3.8; do candidates+=("$p"); done
  fi
  for p in "$HOME"/.pyenv/versions/3.8*/bin/python3.8 /usr/local/bin/python3.8 /usr/bin/python3.8; do
    candidates+=("$p")
  done
  for p in "${candidates[@]}"; do
    if is_python38 "$p"; then echo "$p"; return; fi
  done
}

PY38=$(find_python38 || true)
if [ -z "$PY38" ]; then
  log "SKIPPED: no CPython 3.8 on this machine (looked for \$AIRGROUND_PYTHON38, python3.8 on PATH, pyenv's versions/3.8*, /usr/bin/python3.8)"
  exit 0
fi
log "CPython 3.8: $PY38 ($("$PY38" -c 'import platform; print(platform.python_version())'))"

PIP_SOURCE=()
WH=${AIRGROUND_WHEELHOUSE:-$ROOT/.wheelhouse}
if [ -d "$WH" ] && [ -n "$(find "$WH" -maxdepth 1 \( -name '*.whl' -o -name '*.tar.gz' \) -print -quit)" ]; then
  PIP_SOURCE=(--no-index --find-links "$WH")
  log "installing from the wheelhouse $WH (offline)"
fi

# make_venv DIR WANT-STRING PIP-ARGS...: a venv of PY38 whose stamp records WANT-STRING
make_venv() {
  local dir=$1 want=$2; shift 2
  local stamp="$dir/.requirements.sha256"
  local sum; sum=$(printf '%s' "$want" | sha256sum | cut -d' ' -f1)
  if [ -x "$dir/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sum" ]; then
    log "$(basename "$dir"): up to date"
  else
    log "$(basename "$dir"): installing $*"
    rm -rf "$dir"
    "$PY38" -m venv "$dir"
    "$dir/bin/python" -m pip install -q --disable-pip-version-check "${PIP_SOURCE[@]}" "$@"
    echo "$sum" > "$stamp"
  fi
  local site; site=$("$dir/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
  echo "$ROOT/src" > "$site/airground_formation_src.pth"
}

# PyYAML comes from apt on Noetic (python3-yaml 5.3.1), so noetic.txt does not list it
NOETIC_APT_PINS="PyYAML==5.3.1"
make_venv "$ROOT/.venv38" "$(cat requirements/noetic.txt) $NOETIC_APT_PINS" -r requirements/noetic.txt $NOETIC_APT_PINS
make_venv "$ROOT/.venv38-node" "$NODE_PINS" $NODE_PINS

if [ "${1:-}" = "--setup-only" ]; then
  log "venvs ready (--setup-only: no test run)"
  exit 0
fi

status=0
if [ "${1:-}" != "--node-only" ]; then
log "ROS-free unit suite under Python 3.8 with requirements/noetic.txt"
"$ROOT/.venv38/bin/python" -m pytest -q -p no:cacheprovider -c "$ROOT/pytest.ini" -n 2 test/unit --durations=8 || status=$?
fi
log "node-side tests under Python 3.8 with $NODE_PINS, no numba"
# shellcheck disable=SC2086
"$ROOT/.venv38-node/bin/python" -m pytest -q -p no:cacheprovider -c "$ROOT/pytest.ini" -n 2 --durations=8 -k "$NODE_DESELECT" $NODE_TESTS || {
  s=$?; [ "$status" -ne 0 ] || status=$s; }
exit "$status"
