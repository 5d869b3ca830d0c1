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
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export SEGAME_INSTALL="$_segame_repo/ros2_ws/install"
unset _segame_repo
eval "$_segame_nounset"
unset _segame_nounset
