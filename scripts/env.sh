# Source me: puts the segame venv and the built workspace on this shell's paths.
#   source scripts/env.sh
# colcon's setup.bash reads unset variables: relax nounset while sourcing, restore it after.
_segame_nounset="$(set +o | grep nounset)"
set +u
_segame_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$_segame_repo/.venv/bin/activate"
export AMENT_PREFIX_PATH="$_segame_repo/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# shellcheck disable=SC1091
source "$_segame_repo/ros2_ws/install/setup.bash"
# The ROS wheels' bootstrapper (a .pth of the venv) re-executes every Python start once, to start it again with the
# ROS libraries on LD_LIBRARY_PATH (some 30 ms of each start). Asked here once for the path it sets, every Python
# this shell starts begins with that path and the bootstrapper's own mark that it is set, and runs once.
if [ -z "${_ROS_WHEELS_BOOTSTRAP_COMPLETE:-}" ]; then
  # shellcheck disable=SC2016
  if _segame_ld="$(python -c 'import os; print(os.environ.get("LD_LIBRARY_PATH", ""))')"; then
    export LD_LIBRARY_PATH="$_segame_ld" _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  fi
  unset _segame_ld
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export SEGAME_INSTALL="$_segame_repo/ros2_ws/install"
# command-line tools (segame, ptz_calibrate, segame_scenegen, segame_facility) and the nodes installed beside them (planner,
# ptz_driver, detector) on PATH; each executable stays under lib/<pkg>, as ros2 run expects
export PATH="$SEGAME_INSTALL/segame_bringup/lib/segame_bringup:$SEGAME_INSTALL/segame_planner/lib/segame_planner:$SEGAME_INSTALL/segame_detector/lib/segame_detector:$SEGAME_INSTALL/segame_ptz/lib/segame_ptz:$SEGAME_INSTALL/segame_scenegen/lib/segame_scenegen:$PATH"
unset _segame_repo
eval "$_segame_nounset"
unset _segame_nounset
