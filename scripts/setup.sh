#!/usr/bin/env bash
# 'make setup': install what the package needs and build it. Safe to run again:
# each step is skipped when its result is already there and up to date.
#   Debian 12     : ROS 1 from Debian's archive (apt-get), Python 3.11
#   Ubuntu 20.04  : ROS Noetic from /opt/ros/noetic, Python 3.8
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
log() { printf '[setup] %s\n' "$*"; }

os_id=unknown; os_version=unknown
if [ -r /etc/os-release ]; then
  # shellcheck disable=SC1091
  . /etc/os-release
  os_id=${ID:-unknown}; os_version=${VERSION_ID:-unknown}
fi
case "$os_id:$os_version" in
  debian:12) platform=debian12 ;;
  ubuntu:20.04) platform=noetic ;;
  *)
    echo "airground_formation: unsupported system '$os_id $os_version'." >&2
    echo "Supported: Debian 12 (ROS 1 from Debian's archive) and Ubuntu 20.04 with ROS Noetic." >&2
    echo "Elsewhere, use the container in docker/ (see docs/docker.md)." >&2
    exit 1 ;;
esac

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "airground_formation: installing system packages needs root or sudo." >&2; exit 1; fi
fi

if [ "$platform" = debian12 ]; then
  APT_PACKAGES="ros-core ros-core-python-dev catkin ros-message-generation ros-message-runtime
    python3-rostest python3-rosbag python3-rospy python3-roslaunch python3-std-msgs python3-rosgraph-msgs
    python3-geometry-msgs python3-sensor-msgs python3-std-srvs python3-tf2-msgs rosbash python3-visualization-msgs ros-std-msgs
    ros-geometry-msgs ros-sensor-msgs ros-visualization-msgs catkin-lint cmake build-essential
    python3-venv python3-dev python3-yaml python3-numpy python3-scipy python3-catkin-pkg
    rviz python3-tf2-ros xvfb imagemagick"
else
  if [ ! -r /opt/ros/noetic/setup.bash ]; then
    echo "airground_formation: Ubuntu 20.04 needs ROS Noetic in /opt/ros/noetic (wiki.ros.org/noetic/Installation)." >&2
    exit 1
  fi
  APT_PACKAGES="ros-noetic-ros-base ros-noetic-rostest ros-noetic-rosbag ros-noetic-std-srvs ros-noetic-tf2-msgs ros-noetic-geometry-msgs
    ros-noetic-sensor-msgs ros-noetic-visualization-msgs python3-catkin-lint cmake build-essential
    python3-venv python3-dev python3-yaml python3-numpy python3-scipy
    ros-noetic-rviz ros-noetic-tf2-ros xvfb imagemagick"
fi

missing=""
for pkg in $APT_PACKAGES; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing="$missing $pkg"
  fi
done
if [ -n "$missing" ]; then
  log "installing system packages:$missing"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
else
  log "system packages: all present"
fi

PY=/usr/bin/python3
VENV="$ROOT/.venv"
REQ="$ROOT/requirements/$platform.txt"
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import sys; sys.exit(0 if sys.base_prefix == '/usr' else 1)"; then
  log "creating .venv from $PY (with system site packages, so rospy stays importable)"
  rm -rf "$VENV"
  "$PY" -m venv --system-site-packages "$VENV"
fi
# An offline wheelhouse ('make wheelhouse': .wheelhouse/, or AIRGROUND_WHEELHOUSE) when there
# is one: pip then installs from it alone (Docker builds, air-gapped robots).
PIP_SOURCE=()
WH=${AIRGROUND_WHEELHOUSE:-$ROOT/.wheelhouse}
if [ -d "$WH" ] && [ -n "$(find "$WH" -maxdepth 1 \( -name '*.whl' -o -name '*.tar.gz' \) -print -quit)" ]; then
  PIP_SOURCE=(--no-index --find-links "$WH")
fi
stamp="$VENV/.requirements.sha256"
want=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  log "installing PyPI requirements from requirements/$platform.txt${PIP_SOURCE:+ (offline, from $WH)}"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check "${PIP_SOURCE[@]}" -r "$REQ" || {
    [ "${#PIP_SOURCE[@]}" -eq 0 ] || echo "airground_formation: the wheelhouse $WH lacks some of requirements/$platform.txt: run 'make wheelhouse PLATFORM=$platform' (or remove it to install from PyPI)" >&2
    exit 1; }
  echo "$want" > "$stamp"
else
  log "PyPI requirements: up to date"
fi
# The library is importable from the venv without installing it: a .pth file.
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
echo "$ROOT/src" > "$site/airground_formation_src.pth"

# catkin workspace in an ignored folder, with this repository as its only package.
# The package in the workspace is a folder of links to the repository's entries, not a
# link to the repository itself: the repository holds .ws/ and the venvs, and a package
# folder that contained its own workspace would make rosrun (which searches the package
# folder with find -L) see every node twice or more and ask which to run.
WS="$ROOT/.ws"
PKG="$WS/src/airground_formation"
mkdir -p "$WS/src"
[ -L "$PKG" ] && rm "$PKG"   # the layout of earlier set-ups
mkdir -p "$PKG" "$ROOT/bags"
for entry in "$ROOT"/*; do
  ln -sfn "$entry" "$PKG/$(basename "$entry")"
done
for link in "$PKG"/*; do   # entries since removed from the repository
  if [ -L "$link" ] && [ ! -e "$link" ]; then rm "$link"; fi
done
if [ "$platform" = noetic ]; then
  set +u
  # shellcheck disable=SC1091
  . /opt/ros/noetic/setup.bash
  set -u
fi
log "building the catkin workspace in .ws/"
(cd "$WS" && catkin_make -DPYTHON_EXECUTABLE=$PY -DCATKIN_ENABLE_TESTING=ON > "$WS/build.log" 2>&1) || {
  tail -n 40 "$WS/build.log" >&2; echo "airground_formation: catkin build failed (full log: .ws/build.log)" >&2; exit 1; }
log "ready: .venv/bin/python -m airground_formation --help"
