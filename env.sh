# Source this file (`source env.sh`) for a shell with the project's environment:
# the venv, ROS 2 Jazzy (system install or wheels), the ros2_ws overlay, DDS kept on this
# machine, and a `ros2` command (the real one where it exists, else the venv's ros2_standin).
# Run `make setup` first (make test / make demo do it for you).
_kcs_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$_kcs_root/.venv/bin/activate" ] || [ ! -f "$_kcs_root/ros2_ws/install/setup.bash" ]; then
  echo "env.sh: not set up yet; run 'make setup' in $_kcs_root first" >&2
  return 1 2>/dev/null || exit 1
fi
if [ -f /opt/ros/jazzy/setup.bash ] && [ "$(cat "$_kcs_root/.cache/stamps/venv-env" 2>/dev/null)" = system ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
# shellcheck disable=SC1091
source "$_kcs_root/.venv/bin/activate"
if [ "$(cat "$_kcs_root/.cache/stamps/venv-env" 2>/dev/null)" = wheels ]; then
  # The wheels install their ament index into the venv prefix.
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
fi
# shellcheck disable=SC1091
source "$_kcs_root/ros2_ws/install/local_setup.bash"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# Every discovery slot of a domain in Fast DDS's initial peers (see the profile's comments and
# docs/architecture.md, "DDS discovery"); a profile set before is kept.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_kcs_root/ros2_ws/src/kcs_common/config/fastdds_localhost.xml}"
export NUMBA_CACHE_DIR="$_kcs_root/.cache/numba"
export MPLBACKEND="${MPLBACKEND:-Agg}"
export KCS_ROOT="$_kcs_root"
unset _kcs_root
