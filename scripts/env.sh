# Sourced by the Makefile's scripts: the ROS environment of the built workspace,
# with the project's virtual environment first on PATH.
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
set +u
if [ -r /opt/ros/noetic/setup.bash ]; then . /opt/ros/noetic/setup.bash; fi
. "$ROOT/.ws/devel/setup.bash"
set -u
export PATH="$ROOT/.venv/bin:$PATH"
export MPLBACKEND=Agg
