# Sourced by the Makefile's scripts: the ROS environment of the built workspace,
# with the project's virtual environment first on PATH.
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
set +u
if [ -r /opt/ros/noetic/setup.bash ]; then . /opt/ros/noetic/setup.bash; fi
. "$ROOT/.ws/devel/setup.bash"
set -u
export PATH="$ROOT/.venv/bin:$PATH"
export MPLBACKEND=Agg
# A graph on this machine alone (the master local, neither ROS_IP nor ROS_HOSTNAME set):
# every node advertises and binds 127.0.0.1, so no other host can reach it. In a lab, set
# ROS_IP (docs/lab.md, "Machines, addresses and ports") and this does nothing.
if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ]; then
  case "${ROS_MASTER_URI:-http://localhost:11311}" in
    http://localhost:*|http://127.0.0.1:*) export ROS_IP=127.0.0.1 ;;
  esac
fi
